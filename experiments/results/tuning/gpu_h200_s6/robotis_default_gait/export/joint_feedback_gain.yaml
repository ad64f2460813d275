# joint_feedback_gain.yaml: JointFeedBackGain (24 keys, rad/rad, D per 8 ms sample)
# written by jaxwalk.export; keys, units and ranges: docs/robotis_params.md in the jaxwalk repository
# job: robotis_default_gait
# git_revision: edaf600486edb124336fa78272f17b89c445d101-dirty
# date: 2026-12-15T18:38:25+00:00
# held_out_score: 0.95703125
# notes: tuning job robotis_default_gait (cmaes), preset robotis, searched balance.foot_roll_gyro_p_gain, balance.foot_pitch_gyro_p_gain, balance.foot_roll_angle_p_gain, balance.foot_pitch_angle_p_gain, balance.foot_z_force_p_gain, balance.foot_roll_torque_p_gain, balance.foot_pitch_torque_p_gain, balance.roll_gyro_cut_off_frequency, balance.foot_z_force_cut_off_frequency; exported: final_centre, the held-out winner among the searched candidates. final_centre beats preset:robotis on the held-out worlds: better on the constraints (violation 0.3937 against 0.7342)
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
