# balance_param.yaml: BalanceParam (30 keys; force gains mm/N, D per 8 ms sample, cut-offs Hz)
# written by jaxwalk.export; keys, units and ranges: docs/robotis_params.md in the jaxwalk repository
# job: robotis_default_gait
# git_revision: edaf600486edb124336fa78272f17b89c445d101-dirty
# date: 2026-12-15T18:38:25+00:00
# held_out_score: 0.95703125
# notes: tuning job robotis_default_gait (cmaes), preset robotis, searched balance.foot_roll_gyro_p_gain, balance.foot_pitch_gyro_p_gain, balance.foot_roll_angle_p_gain, balance.foot_pitch_angle_p_gain, balance.foot_z_force_p_gain, balance.foot_roll_torque_p_gain, balance.foot_pitch_torque_p_gain, balance.roll_gyro_cut_off_frequency, balance.foot_z_force_cut_off_frequency; exported: final_centre, the held-out winner among the searched candidates. final_centre beats preset:robotis on the held-out worlds: better on the constraints (violation 0.3937 against 0.7342)
# jaxwalk_version: 0.1.0
cob_x_offset_m: -0.015
cob_y_offset_m: 0.0
hip_roll_swap_angle_rad: 0.0
foot_roll_gyro_p_gain: 0.4838235676288605
foot_roll_gyro_d_gain: 0.0
foot_pitch_gyro_p_gain: 0.2705228626728058
foot_pitch_gyro_d_gain: 0.0
foot_roll_angle_p_gain: 0.2947311997413635
foot_roll_angle_d_gain: 0.0
foot_pitch_angle_p_gain: 0.20077639818191528
foot_pitch_angle_d_gain: 0.0
foot_x_force_p_gain: 0.025
foot_x_force_d_gain: 0.0
foot_y_force_p_gain: 0.025
foot_y_force_d_gain: 0.0
foot_z_force_p_gain: 0.0036216697189956903
foot_z_force_d_gain: 0.0
foot_roll_torque_p_gain: 0.00036855318467132747
foot_roll_torque_d_gain: 0.0
foot_pitch_torque_p_gain: 0.0003809995832853019
foot_pitch_torque_d_gain: 0.0
roll_gyro_cut_off_frequency: 25.711101531982422
pitch_gyro_cut_off_frequency: 40.0
roll_angle_cut_off_frequency: 40.0
pitch_angle_cut_off_frequency: 40.0
foot_x_force_cut_off_frequency: 20.0
foot_y_force_cut_off_frequency: 20.0
foot_z_force_cut_off_frequency: 16.95755386352539
foot_roll_torque_cut_off_frequency: 20.0
foot_pitch_torque_cut_off_frequency: 20.0
