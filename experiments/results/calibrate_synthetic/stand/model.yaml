format: jaxwalk-calibrated-model-1
base:
  variant: johnny5
  sole: rubber
  servo: dynamixel_mid
fit:
- servo_hip
- servo_knee
- servo_ankle
- latency
- sole_k
- ft_scale
- ft_offset
- gyro_bias
- trunk_mass
- com_offset
constants:
  servo_hip:
    value:
    - 0.7518138289451599
    sigma:
    - 0.01813733939420544
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: 'factor on the hip servos'' K_pp, K_vp, K_vi (jaxwalk.servo register scales: assumption; the variants explore
      x0.5-1)'
  servo_knee:
    value:
    - 0.7814973592758179
    sigma:
    - 0.010268124865497334
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the knee servos' loops (as servo_hip)
  servo_ankle:
    value:
    - 1.005043387413025
    sigma:
    - 0.012400655516134363
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the ankle servos' loops (as servo_hip)
  latency:
    value:
    - 0.0
    sigma:
    - 0.0
    identified: true
    unit: tick
    start:
    - 1.0
    threshold_1sigma: 0.5
    threshold_kind: absolute
    meaning: 'command latency, ticks of 8 ms (ROBOTIS framework: 1, jaxwalk.servo)'
  sole_k:
    value:
    - 0.625186562538147
    sigma:
    - 0.010926461360997732
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.1
    threshold_kind: relative
    meaning: 'factor on the rubber soles'' pitch/roll stiffness (build_mjcf.py 1e6 N/m per foot: assumption)'
  ft_scale:
    value:
    - 1.2230547666549683
    sigma:
    - 0.015273608080827828
    identified: false
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.01
    threshold_kind: relative
    meaning: F/T scale of both feet, eq. (6.5) (1 = perfect calibration)
    not_identified_because: 1-sigma [0.012] (relative) above the threshold 0.01
  ft_offset:
    value:
    - -3.731130361557007
    - -6.424525737762451
    sigma:
    - 3.5622038768294813
    - 3.4862524051954313
    identified: false
    unit: N
    start:
    - 0.0
    - 0.0
    threshold_1sigma: 2.0
    threshold_kind: absolute
    meaning: F/T Fz offsets right, left (eq. (6.3) air wrench error)
    not_identified_because: 1-sigma [3.562 3.486] N above the threshold 2
  gyro_bias:
    value:
    - 0.0031287861056625843
    - 0.0030451000202447176
    - 0.0005586488987319171
    sigma:
    - 0.0007539893181385008
    - 0.0007922414032379797
    - 0.0007504857615568763
    identified: true
    unit: rad/s
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.001
    threshold_kind: absolute
    meaning: 'gyro bias, imu_link axes (MicroStrain: none by default, jaxwalk.sensors)'
  trunk_mass:
    value:
    - -4.913273811340332
    sigma:
    - 0.3103074810123397
    identified: true
    unit: kg
    start:
    - 0.0
    threshold_1sigma: 0.5
    threshold_kind: absolute
    meaning: 'mass added to the pelvis/upper body (thesis 6.1: 48.5 kg weighed, URDF 42.5 kg)'
  com_offset:
    value:
    - 0.005182516761124134
    - -0.007373784203082323
    - -0.053247205913066864
    sigma:
    - 0.0006718715583273973
    - 0.00102157430722409
    - 0.006031766670366273
    identified: false
    unit: m
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.003
    threshold_kind: absolute
    meaning: pelvis CoM shift, pelvis frame (randomize.ModelSpec range +-0.02 / 0.01 / 0.02 m)
    not_identified_because: 1-sigma [0.001 0.001 0.006] m above the threshold 0.003
not_identified:
- ft_scale
- ft_offset
- com_offset
residual_rms:
  normalised_before:
    q: 6.592604876597014
    ft: 11.504850062767568
    gyro: 18.857832132846518
    accel: 11.928083947988235
    tilt: 2.0286116255489848
  normalised_after:
    q: 3.0865913028752874
    ft: 3.9787458360162975
    gyro: 5.769980194778615
    accel: 17.033889623109793
    tilt: 1.2005507199605348
  si_before:
    q: 0.0006592604876597014
    ft_force_N: 12.336890123883956
    ft_torque_Nm: 4.67781668688554
    gyro: 0.03771566426569303
    accel: 0.23856167895976468
    tilt: 0.00405722325109797
  si_after:
    q: 0.00030865913028752873
    ft_force_N: 8.985798270095426
    ft_torque_Nm: 1.386674826807193
    gyro: 0.01153996038955723
    accel: 0.3406777924621958
    tilt: 0.00240110143992107
  noise_scales:
    q: 0.0001
    ft_force:
    - 2.0
    - 2.0
    - 3.0
    ft_torque:
    - 0.3
    - 0.3
    - 0.1
    gyro: 0.002
    accel: 0.02
    tilt: 0.002
singular_values:
- 1.9167508423478472
- 1.4522611916818853
- 1.3626790463801473
- 1.0064478473113863
- 0.9998907236227512
- 0.9953943226985794
- 0.975443944526596
- 0.9509899455832137
- 0.8757031604220442
- 0.6517142565510133
- 0.3733832138898542
- 0.34145223477807685
- 0.17744738463885018
- 0.1470659022381163
latency_costs:
  0: 182070.86405506323
  1: 182256.69156618448
  2: 182256.69156618448
  3: 182256.69156618448
logs:
- path: experiments/results/calibrate_synthetic/stand.bag
  sha256: f1f863015a2085e4be309335dbc5606e1137b767025454453b1b1433086d42ed
  duration_s: 3.2880000000000003
  ticks: 412
settings:
  window_s: 0.5
  stride_s: null
  spans:
  - - 0.8
    - 3.3
  start: johnny5
  method: lm
  iterations: 10
  windows: 5
  residuals: 9120
  cost_before: 514682.8903476434
  cost_after: 182070.86405506323
  wall_s: 743.8
