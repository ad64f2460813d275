# joint_feedback_gain.yaml: JointFeedBackGain (24 keys, rad/rad, D per 8 ms sample)
# written by jaxwalk.export (ROBOTIS_STACK.md sec. 6)
# job: robotis_default_gait
# git_revision: 9630b560f8d07d3a12ef1d1764d7bf9bc74802e3-dirty
# date: 2026-12-14T01:44:00+00:00
# held_out_score: 0.9765625
# notes: tuning job robotis_default_gait (cmaes), preset robotis, searched balance.foot_roll_gyro_p_gain, balance.foot_pitch_gyro_p_gain, balance.foot_roll_angle_p_gain, balance.foot_pitch_angle_p_gain, balance.foot_z_force_p_gain, balance.foot_roll_torque_p_gain, balance.foot_pitch_torque_p_gain, balance.roll_gyro_cut_off_frequency, balance.foot_z_force_cut_off_frequency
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
