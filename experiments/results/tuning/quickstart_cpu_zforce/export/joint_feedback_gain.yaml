# joint_feedback_gain.yaml: JointFeedBackGain (24 keys, rad/rad, D per 8 ms sample)
# written by jaxwalk.export; keys, units and ranges: docs/robotis_params.md in the jaxwalk repository
# job: quickstart
# git_revision: cc8b12f18cc887357a46e667ad0fe6f70b3f721c-dirty
# date: 2026-12-15T20:16:24+00:00
# held_out_score: 0.9166666666666666
# notes: tuning job quickstart (cmaes), preset robotis, searched balance.foot_z_force_p_gain, balance.foot_z_force_cut_off_frequency; exported: tuned, the held-out winner among the searched candidates. tuned beats preset:robotis on the held-out worlds: peak_landing_fz better by 67.99 (95 % interval of the improvement +37.28 .. +100.9; paired bootstrap over the 24 held-out rollouts, 2000 resamples)
# jaxwalk_version: 0.1.0
r_leg_hip_y_p_gain: 1.0
r_leg_hip_r_p_gain: 1.5
r_leg_hip_p_p_gain: 0.15
r_leg_kn_p_p_gain: 0.15
r_leg_an_p_p_gain: 0.05
r_leg_an_r_p_gain: 0.05
l_leg_hip_y_p_gain: 1.0
l_leg_hip_r_p_gain: 1.5
l_leg_hip_p_p_gain: 0.15
l_leg_kn_p_p_gain: 0.15
l_leg_an_p_p_gain: 0.05
l_leg_an_r_p_gain: 0.05
r_leg_hip_y_d_gain: 0.0
r_leg_hip_r_d_gain: 0.0
r_leg_hip_p_d_gain: 0.0
r_leg_kn_p_d_gain: 0.0
r_leg_an_p_d_gain: 0.0
r_leg_an_r_d_gain: 0.0
l_leg_hip_y_d_gain: 0.0
l_leg_hip_r_d_gain: 0.0
l_leg_hip_p_d_gain: 0.0
l_leg_kn_p_d_gain: 0.0
l_leg_an_p_d_gain: 0.0
l_leg_an_r_d_gain: 0.0
