# balance_param.yaml: BalanceParam (30 keys; force gains mm/N, D per 8 ms sample, cut-offs Hz)
# written by jaxwalk.export; keys, units and ranges: docs/robotis_params.md in the jaxwalk repository
# job: quickstart
# git_revision: cc8b12f18cc887357a46e667ad0fe6f70b3f721c-dirty
# date: 2026-12-15T20:16:24+00:00
# held_out_score: 0.9166666666666666
# notes: tuning job quickstart (cmaes), preset robotis, searched balance.foot_z_force_p_gain, balance.foot_z_force_cut_off_frequency; exported: tuned, the held-out winner among the searched candidates. tuned beats preset:robotis on the held-out worlds: peak_landing_fz better by 67.99 (95 % interval of the improvement +37.28 .. +100.9; paired bootstrap over the 24 held-out rollouts, 2000 resamples)
# jaxwalk_version: 0.1.0
cob_x_offset_m: -0.015
cob_y_offset_m: 0.0
hip_roll_swap_angle_rad: 0.0
foot_roll_gyro_p_gain: 0.25
foot_roll_gyro_d_gain: 0.0
foot_pitch_gyro_p_gain: 0.25
foot_pitch_gyro_d_gain: 0.0
foot_roll_angle_p_gain: 0.35
foot_roll_angle_d_gain: 0.0
foot_pitch_angle_p_gain: 0.25
foot_pitch_angle_d_gain: 0.0
foot_x_force_p_gain: 0.025
foot_x_force_d_gain: 0.0
foot_y_force_p_gain: 0.025
foot_y_force_d_gain: 0.0
foot_z_force_p_gain: 0.005523249972611666
foot_z_force_d_gain: 0.0
foot_roll_torque_p_gain: 0.0006
foot_roll_torque_d_gain: 0.0
foot_pitch_torque_p_gain: 0.0003
foot_pitch_torque_d_gain: 0.0
roll_gyro_cut_off_frequency: 40.0
pitch_gyro_cut_off_frequency: 40.0
roll_angle_cut_off_frequency: 40.0
pitch_angle_cut_off_frequency: 40.0
foot_x_force_cut_off_frequency: 20.0
foot_y_force_cut_off_frequency: 20.0
foot_z_force_cut_off_frequency: 34.769798278808594
foot_roll_torque_cut_off_frequency: 20.0
foot_pitch_torque_cut_off_frequency: 20.0
