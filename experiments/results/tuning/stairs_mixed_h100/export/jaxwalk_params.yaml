# jaxwalk parameter file
# written by jaxwalk.export; keys, units and ranges: docs/robotis_params.md in the jaxwalk repository
# job: stairs_mixed
# git_revision: 2bf07bb71e8e5968dd17ec6df857ff0fb511ba5c-dirty
# date: 2026-12-22T16:25:45+00:00
# held_out_score: 34.88305243001844
# notes: tuning job stairs_mixed (cmaes), preset thesis_start, searched gait.stair_lean, gait.stair_lead_lean, gait.stair_cob_drop, thesis.impact_d, thesis.impact_k, thesis.dsp_fz_p, thesis.zmp_p, thesis.landing_threshold, thesis.swinging_threshold, balance.foot_roll_torque_p_gain, balance.foot_pitch_torque_p_gain, balance.foot_roll_torque_d_gain, balance.foot_pitch_torque_d_gain, balance.foot_roll_angle_p_gain, balance.foot_pitch_angle_p_gain; exported: final_centre, the held-out winner among the searched candidates. final_centre beats preset:thesis_start on the held-out worlds: better on the constraints (violation 0.6531 against 0.95)
# jaxwalk_version: 0.1.0
schema: jaxwalk.params
schema_version: 1
controller: thesis
provenance: {job: stairs_mixed, git_revision: 2bf07bb71e8e5968dd17ec6df857ff0fb511ba5c-dirty, date: '2026-12-22T16:25:45+00:00',
  held_out_score: 34.88305243001844, notes: 'tuning job stairs_mixed (cmaes), preset thesis_start, searched gait.stair_lean,
    gait.stair_lead_lean, gait.stair_cob_drop, thesis.impact_d, thesis.impact_k, thesis.dsp_fz_p, thesis.zmp_p, thesis.landing_threshold,
    thesis.swinging_threshold, balance.foot_roll_torque_p_gain, balance.foot_pitch_torque_p_gain, balance.foot_roll_torque_d_gain,
    balance.foot_pitch_torque_d_gain, balance.foot_roll_angle_p_gain, balance.foot_pitch_angle_p_gain; exported: final_centre,
    the held-out winner among the searched candidates. final_centre beats preset:thesis_start on the held-out worlds: better
    on the constraints (violation 0.6531 against 0.95)', jaxwalk_version: 0.1.0}
parameters:
  common:
    mass: {value: 48.5, unit: kg, lower: 20.0, upper: 80.0, description: 'total mass used by the controller (ROBOTIS 42.533,
        Johnny #5 48.5)'}
    gravity: {value: 9.8, unit: m/s^2, lower: 9.7, upper: 9.9, description: gravity used by the controller (ROBOTIS 9.8)}
    dt: {value: 0.008, unit: s, lower: 0.001, upper: 0.02, description: control period T_s}
    pitch_torque_uses_roll_gains: {value: 0.0, unit: '1', lower: 0.0, upper: 1.0, description: '1: ROBOTIS bug, pitch-torque
        PD uses the roll-torque gains (§5.6)'}
  balance:
    cob_x_offset_m: {value: -0.015, unit: m, lower: -0.1, upper: 0.1, description: constant CoB x shift in the robot frame}
    cob_y_offset_m: {value: 0.0, unit: m, lower: -0.1, upper: 0.1, description: constant CoB y shift}
    hip_roll_swap_angle_rad: {value: 0.0, unit: rad, lower: 0.0, upper: 0.05, description: peak hip-roll feedforward after
        IK in SSP (§4)}
    foot_roll_gyro_p_gain: {value: 0.3, unit: x(-0.1) rad/(rad/s), lower: 0.0, upper: 2.0, description: foot roll from roll
        rate (eq. 4.5)}
    foot_roll_gyro_d_gain: {value: 0.0, unit: x(-0.1) rad/(rad/s) per sample, lower: 0.0, upper: 2.0, description: per-cycle
        D}
    foot_pitch_gyro_p_gain: {value: 0.3, unit: x(-0.1) rad/(rad/s), lower: 0.0, upper: 2.0, description: foot pitch from pitch
        rate (eq. 4.5)}
    foot_pitch_gyro_d_gain: {value: 0.0, unit: x(-0.1) rad/(rad/s) per sample, lower: 0.0, upper: 2.0, description: per-cycle
        D}
    foot_roll_angle_p_gain: {value: 0.7095992565155029, unit: x(-1) rad/rad, lower: 0.0, upper: 2.0, description: foot roll
        from IMU roll (eq. 4.4)}
    foot_roll_angle_d_gain: {value: 0.0, unit: x(-1) rad/rad per sample, lower: 0.0, upper: 2.0, description: per-cycle D}
    foot_pitch_angle_p_gain: {value: 0.1281328648328781, unit: x(-1) rad/rad, lower: 0.0, upper: 2.0, description: foot pitch
        from IMU pitch (eq. 4.4)}
    foot_pitch_angle_d_gain: {value: 0.0, unit: x(-1) rad/rad per sample, lower: 0.0, upper: 2.0, description: per-cycle D}
    foot_x_force_p_gain: {value: 0.05, unit: mm/N, lower: 0.0, upper: 0.1, description: foot x from Fx error (x0.001 -> m/N)}
    foot_x_force_d_gain: {value: 0.001, unit: mm/N per sample, lower: 0.0, upper: 0.1, description: per-cycle D}
    foot_y_force_p_gain: {value: 0.05, unit: mm/N, lower: 0.0, upper: 0.1, description: foot y from Fy error (x0.001 -> m/N)}
    foot_y_force_d_gain: {value: 0.001, unit: mm/N per sample, lower: 0.0, upper: 0.1, description: per-cycle D}
    foot_z_force_p_gain: {value: 0.02, unit: mm/N, lower: 0.0, upper: 0.1, description: foot z from Fz error (x0.001 -> m/N)}
    foot_z_force_d_gain: {value: 0.001, unit: mm/N per sample, lower: 0.0, upper: 0.1, description: per-cycle D}
    foot_roll_torque_p_gain: {value: 0.0007814117125235498, unit: rad/(N m), lower: 0.0, upper: 0.1, description: foot roll
        from Tx (CoP to the sole origin)}
    foot_roll_torque_d_gain: {value: 9.138906898442656e-05, unit: rad/(N m) per sample, lower: 0.0, upper: 0.1, description: per-cycle
        D}
    foot_pitch_torque_p_gain: {value: 0.0009808827890083194, unit: rad/(N m), lower: 0.0, upper: 0.1, description: foot pitch
        from Ty (CoP to the sole origin)}
    foot_pitch_torque_d_gain: {value: 0.0004105935513507575, unit: rad/(N m) per sample, lower: 0.0, upper: 0.1, description: per-cycle
        D}
    roll_gyro_cut_off_frequency: {value: 12.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    pitch_gyro_cut_off_frequency: {value: 12.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    roll_angle_cut_off_frequency: {value: 12.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    pitch_angle_cut_off_frequency: {value: 12.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    foot_x_force_cut_off_frequency: {value: 10.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    foot_y_force_cut_off_frequency: {value: 10.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    foot_z_force_cut_off_frequency: {value: 10.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass cut-off
        (eq. 4.1-4.3); <= 0: no filtering'}
    foot_roll_torque_cut_off_frequency: {value: 10.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass
        cut-off (eq. 4.1-4.3); <= 0: no filtering'}
    foot_pitch_torque_cut_off_frequency: {value: 10.0, unit: Hz, lower: 0.0, upper: 50.0, description: 'first-order low-pass
        cut-off (eq. 4.1-4.3); <= 0: no filtering'}
  balance_offset:
    r_leg_to_body_roll_gain: {value: 0.0, unit: deg/deg, lower: -5.0, upper: 5.0, description: 'desired roll feedforward,
        left support'}
    l_leg_to_body_roll_gain: {value: 0.0, unit: deg/deg, lower: -5.0, upper: 5.0, description: 'desired roll feedforward,
        right support'}
    r_leg_to_body_pitch_gain: {value: 0.0, unit: deg/deg, lower: -5.0, upper: 5.0, description: 'desired pitch feedforward,
        left support'}
    l_leg_to_body_pitch_gain: {value: 0.0, unit: deg/deg, lower: -5.0, upper: 5.0, description: 'desired pitch feedforward,
        right support'}
  joint_feedback:
    p:
      value: [1.0, 1.5, 0.15, 0.15, 0.05, 0.05, 1.0, 1.5, 0.15, 0.15, 0.05, 0.05]
      unit: rad/rad
      lower: 0.0
      upper: 3.0
      description: joint feedback P after IK (Table E.5)
    d:
      value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      unit: rad/rad per sample
      lower: 0.0
      upper: 3.0
      description: joint feedback D (per sample)
  ft_calibration:
    air_r:
      value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      unit: N, N m
      lower: -3000.0
      upper: 3000.0
      description: right F/T reading in the air (eq. 6.3)
    air_l:
      value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      unit: N, N m
      lower: -3000.0
      upper: 3000.0
      description: left F/T reading in the air
    gnd_r:
      value: [0.0, 0.0, 237.65, 0.0, 0.0, 0.0]
      unit: N, N m
      lower: -3000.0
      upper: 3000.0
      description: right F/T reading standing (eq. 6.5)
    gnd_l:
      value: [0.0, 0.0, 237.65, 0.0, 0.0, 0.0]
      unit: N, N m
      lower: -3000.0
      upper: 3000.0
      description: left F/T reading standing
    force_clip: {value: 2000.0, unit: N, lower: 100.0, upper: 5000.0, description: '|F| clip of the scaled forces'}
    torque_clip: {value: 300.0, unit: N m, lower: 10.0, upper: 1000.0, description: '|T| clip of the scaled torques'}
  saturation:
    cob_xyz: {value: 0.05, unit: m, lower: 0.0, upper: 0.1, description: CoB position correction limit (Table E.9)}
    cob_rp: {value: 0.2617993877991494, unit: rad, lower: 0.0, upper: 0.3, description: CoB roll/pitch correction limit}
    foot_xy: {value: 0.01, unit: m, lower: 0.0, upper: 0.1, description: foot x/y correction limit (Table E.9)}
    foot_z: {value: 0.03, unit: m, lower: 0.0, upper: 0.1, description: foot z correction limit}
    foot_rp: {value: 0.13, unit: rad, lower: 0.0, upper: 0.3, description: foot roll/pitch correction limit}
  thesis:
    landing_threshold: {value: -174.07876586914062, unit: N, lower: -500.0, upper: -20.0, description: landing detector true
        below (Sec. 4.2.1)}
    swinging_threshold: {value: -34.28171157836914, unit: N, lower: -300.0, upper: 0.0, description: landing detector false
        above}
    raising_duration: {value: 0.1, unit: s, lower: 0.0, upper: 0.4, description: RAISING phase length at SSP start}
    landing_duration: {value: 0.16, unit: s, lower: 0.0, upper: 0.4, description: LANDING phase length at SSP end}
    imu_xy_correction: {value: 1.0, unit: '1', lower: 0.0, upper: 1.0, description: '1: x/y/z IMU foot correction (eq. 4.12),
        0: z only (4.6)'}
    dsp_fz_p: {value: 8.51149161462672e-06, unit: m/N, lower: 0.0, upper: 0.001, description: DSP force-difference PD P (eq.
        4.15)}
    dsp_fz_d: {value: 0.0, unit: m s/N, lower: 0.0, upper: 0.0001, description: DSP force-difference PD D}
    impact_m: {value: 0.0, unit: N s^2/m, lower: 0.0, upper: 10000.0, description: impact reducer k_m (eq. 4.18)}
    impact_d: {value: 6318.1318359375, unit: N s/m, lower: 0.0, upper: 100000.0, description: impact reducer k_d}
    impact_k: {value: 13187.736328125, unit: N/m, lower: 0.0, upper: 1000000.0, description: impact reducer k_p}
    impact_ramp_time: {value: 0.1, unit: s, lower: 0.008, upper: 1.0, description: sinusoidal ramp of the desired force after
        impact}
    landing_offset_enable: {value: 1.0, unit: '1', lower: 0.0, upper: 1.0, description: early-landing offset Delta z_offset
        on/off}
    z_return_time: {value: 0.4, unit: s, lower: 0.008, upper: 2.0, description: quintic return of the vertical corrections
        to zero}
    zmp_p: {value: 0.0034036030992865562, unit: m/m, lower: 0.0, upper: 1.0, description: ZMP control P on the CoB (Sec. 4.2.6)}
    zmp_d: {value: 0.0, unit: s, lower: 0.0, upper: 0.5, description: ZMP control D}
    use_r_ft: {value: 0.0, unit: '1', lower: 0.0, upper: 1.0, description: '1: include r_ft x F in the torques (eq. 4.20)'}
    r_ft: {value: 0.0275, unit: m, lower: 0.0, upper: 0.1, description: F/T centre above the sole (eq. 4.21)}
    cob_roll_offset: {value: 0.0, unit: rad, lower: -0.1, upper: 0.1, description: CoB roll offset (Table E.6)}
    cob_pitch_offset: {value: 0.0, unit: rad, lower: -0.1, upper: 0.1, description: CoB pitch offset (Table E.6)}
  safety:
    fall_angle: {value: 0.23, unit: rad, lower: 0.05, upper: 1.0, description: fall detection threshold (Sec. 4.3.2)}
    freeze_time: {value: 0.2, unit: s, lower: 0.0, upper: 5.0, description: frozen-sensor period for a comm breakdown (Sec.
        4.3.3)}
    fall_enable: {value: 1.0, unit: '1', lower: 0.0, upper: 1.0, description: fall detection stops the robot}
    comm_enable: {value: 1.0, unit: '1', lower: 0.0, upper: 1.0, description: comm-breakdown detection stops the robot}
  gait:
    stair_lean: {value: 0.09089050441980362, unit: rad, lower: -0.5, upper: 0.5, description: 'CoB pitch 0 -> lean -> 0 over
        each upper-support step (thesis 7.4: relieve the knees)'}
    stair_lead_lean: {value: -0.012071669101715088, unit: rad, lower: -0.5, upper: 0.5, description: 'the same over each lower-support
        step (< 0 leans back, frees the lead hip)'}
    stair_cob_drop: {value: 0.016735441982746124, unit: m, lower: 0.0, upper: 0.3, description: CoB height lowered at the
        end of each step leaving the feet on two levels (7.4)}
si_view_of_balance:
  cob_x_offset_m: {value: -0.015, unit: m}
  cob_y_offset_m: {value: 0.0, unit: m}
  hip_roll_swap_angle_rad: {value: 0.0, unit: rad}
  foot_roll_gyro_p_gain: {value: -0.03, unit: rad/(rad/s)}
  foot_roll_gyro_d_gain: {value: -0.0, unit: rad/(rad/s) s}
  foot_pitch_gyro_p_gain: {value: -0.03, unit: rad/(rad/s)}
  foot_pitch_gyro_d_gain: {value: -0.0, unit: rad/(rad/s) s}
  foot_roll_angle_p_gain: {value: -0.7095992565155029, unit: rad/rad}
  foot_roll_angle_d_gain: {value: -0.0, unit: rad/rad s}
  foot_pitch_angle_p_gain: {value: -0.1281328648328781, unit: rad/rad}
  foot_pitch_angle_d_gain: {value: -0.0, unit: rad/rad s}
  foot_x_force_p_gain: {value: 5.0e-05, unit: m/N}
  foot_x_force_d_gain: {value: 8.0e-09, unit: m/N s}
  foot_y_force_p_gain: {value: 5.0e-05, unit: m/N}
  foot_y_force_d_gain: {value: 8.0e-09, unit: m/N s}
  foot_z_force_p_gain: {value: 2.0e-05, unit: m/N}
  foot_z_force_d_gain: {value: 8.0e-09, unit: m/N s}
  foot_roll_torque_p_gain: {value: 0.0007814117125235498, unit: rad/(N m)}
  foot_roll_torque_d_gain: {value: 7.311125518754124e-07, unit: rad/(N m) s}
  foot_pitch_torque_p_gain: {value: 0.0009808827890083194, unit: rad/(N m)}
  foot_pitch_torque_d_gain: {value: 3.28474841080606e-06, unit: rad/(N m) s}
  roll_gyro_cut_off_frequency: {value: 12.0, unit: Hz}
  pitch_gyro_cut_off_frequency: {value: 12.0, unit: Hz}
  roll_angle_cut_off_frequency: {value: 12.0, unit: Hz}
  pitch_angle_cut_off_frequency: {value: 12.0, unit: Hz}
  foot_x_force_cut_off_frequency: {value: 10.0, unit: Hz}
  foot_y_force_cut_off_frequency: {value: 10.0, unit: Hz}
  foot_z_force_cut_off_frequency: {value: 10.0, unit: Hz}
  foot_roll_torque_cut_off_frequency: {value: 10.0, unit: Hz}
  foot_pitch_torque_cut_off_frequency: {value: 10.0, unit: Hz}
