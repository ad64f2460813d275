# balance_param.yaml: BalanceParam (30 keys; force gains mm/N, D per 8 ms sample, cut-offs Hz)
# written by jaxwalk.export (ROBOTIS_STACK.md sec. 6)
# job: robotis_default_gait
# git_revision: 9630b560f8d07d3a12ef1d1764d7bf9bc74802e3-dirty
# date: 2026-12-14T01:44:00+00:00
# held_out_score: 0.9765625
# notes: tuning job robotis_default_gait (cmaes), preset robotis, searched balance.foot_roll_gyro_p_gain, balance.foot_pitch_gyro_p_gain, balance.foot_roll_angle_p_gain, balance.foot_pitch_angle_p_gain, balance.foot_z_force_p_gain, balance.foot_roll_torque_p_gain, balance.foot_pitch_torque_p_gain, balance.roll_gyro_cut_off_frequency, balance.foot_z_force_cut_off_frequency
# jaxwalk_version: 0.1.0
cob_x_offset_m: -0.015
cob_y_offset_m: 0.0
hip_roll_swap_angle_rad: 0.0
foot_roll_gyro_p_gain: 0.7717311382293701
foot_roll_gyro_d_gain: 0.0
foot_pitch_gyro_p_gain: 0.11717945337295532
foot_pitch_gyro_d_gain: 0.0
foot_roll_angle_p_gain: 0.08679334819316864
foot_roll_angle_d_gain: 0.0
foot_pitch_angle_p_gain: 1.367336630821228
foot_pitch_angle_d_gain: 0.0
foot_x_force_p_gain: 0.025
foot_x_force_d_gain: 0.0
foot_y_force_p_gain: 0.025
foot_y_force_d_gain: 0.0
foot_z_force_p_gain: 0.0004999021766707301
foot_z_force_d_gain: 0.0
foot_roll_torque_p_gain: 5.329747364157811e-05
foot_roll_torque_d_gain: 0.0
foot_pitch_torque_p_gain: 8.842365787131712e-05
foot_pitch_torque_d_gain: 0.0
roll_gyro_cut_off_frequency: 4.197484970092773
pitch_gyro_cut_off_frequency: 40.0
roll_angle_cut_off_frequency: 40.0
pitch_angle_cut_off_frequency: 40.0
foot_x_force_cut_off_frequency: 20.0
foot_y_force_cut_off_frequency: 20.0
foot_z_force_cut_off_frequency: 47.882972717285156
foot_roll_torque_cut_off_frequency: 20.0
foot_pitch_torque_cut_off_frequency: 20.0
