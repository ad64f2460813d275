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
    - 0.8518555760383606
    sigma:
    - 0.019501976959518535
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
    - 0.7597450613975525
    sigma:
    - 0.020259090479521763
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the knee servos' loops (as servo_hip)
  servo_ankle:
    value:
    - 1.1305583715438843
    sigma:
    - 0.02978959883057705
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the ankle servos' loops (as servo_hip)
  latency:
    value:
    - 1.0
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
    - 1.239574670791626
    sigma:
    - 0.07802992906909216
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.1
    threshold_kind: relative
    meaning: 'factor on the rubber soles'' pitch/roll stiffness (build_mjcf.py 1e6 N/m per foot: assumption)'
  ft_scale:
    value:
    - 1.089261531829834
    sigma:
    - 0.036600568086977134
    identified: false
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.01
    threshold_kind: relative
    meaning: F/T scale of both feet, eq. (6.5) (1 = perfect calibration)
    not_identified_because: 1-sigma [0.034] (relative) above the threshold 0.01
  ft_offset:
    value:
    - 28.667898178100586
    - -3.95858097076416
    sigma:
    - 10.425821014691687
    - 10.833948181773025
    identified: false
    unit: N
    start:
    - 0.0
    - 0.0
    threshold_1sigma: 2.0
    threshold_kind: absolute
    meaning: F/T Fz offsets right, left (eq. (6.3) air wrench error)
    not_identified_because: 1-sigma [10.426 10.834] N above the threshold 2
  gyro_bias:
    value:
    - 0.0061805956065654755
    - -0.007251649629324675
    - 0.006824943237006664
    sigma:
    - 0.0061892433289137405
    - 0.006252490752633256
    - 0.006071658504654337
    identified: false
    unit: rad/s
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.001
    threshold_kind: absolute
    meaning: 'gyro bias, imu_link axes (MicroStrain: none by default, jaxwalk.sensors)'
    not_identified_because: 1-sigma [0.006 0.006 0.006] rad/s above the threshold 0.001
  trunk_mass:
    value:
    - -3.088491439819336
    sigma:
    - 1.2982575564939025
    identified: false
    unit: kg
    start:
    - 0.0
    threshold_1sigma: 0.5
    threshold_kind: absolute
    meaning: 'mass added to the pelvis/upper body (thesis 6.1: 48.5 kg weighed, URDF 42.5 kg)'
    not_identified_because: 1-sigma [1.298] kg above the threshold 0.5
  com_offset:
    value:
    - 0.006733099929988384
    - 0.00800043810158968
    - 0.030790837481617928
    sigma:
    - 0.0022628465755631243
    - 0.0030173827701822187
    - 0.01154906023056798
    identified: false
    unit: m
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.003
    threshold_kind: absolute
    meaning: pelvis CoM shift, pelvis frame (randomize.ModelSpec range +-0.02 / 0.01 / 0.02 m)
    not_identified_because: 1-sigma [0.002 0.003 0.012] m above the threshold 0.003
not_identified:
- ft_scale
- ft_offset
- gyro_bias
- trunk_mass
- com_offset
residual_rms:
  normalised_before:
    q: 17.91618120839423
    ft: 29.471651739386928
    gyro: 47.12720109820623
    accel: 33.075491300417085
    tilt: 3.893577184633217
  normalised_after:
    q: 8.57930042500227
    ft: 14.078363480793808
    gyro: 27.091156529241932
    accel: 19.339542725179864
    tilt: 2.03574479947671
  si_before:
    q: 0.0017916181208394234
    ft_force_N: 59.19969291492616
    ft_torque_Nm: 9.352850975327286
    gyro: 0.09425440219641246
    accel: 0.6615098260083417
    tilt: 0.007787154369266434
  si_after:
    q: 0.0008579300425002269
    ft_force_N: 27.637653895982556
    ft_torque_Nm: 4.310944524640005
    gyro: 0.05418231305848386
    accel: 0.3867908545035974
    tilt: 0.00407148959895342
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
- 1.710378450179647
- 1.3221493634222934
- 1.2044042416875393
- 1.128809324940215
- 1.0089414023709193
- 1.0034496733725335
- 0.9784694640285968
- 0.9691587658081378
- 0.8771953623099782
- 0.8305403421320986
- 0.7188522212906241
- 0.6546988962242825
- 0.4755147701937262
- 0.2223036700015969
autocorr_ticks: 12.403758616940141
latency_costs:
  0: 1316109.4370471225
  1: 939408.1930393288
  2: 1339299.3235522571
  3: 1960302.5927051462
logs:
- path: /tmp/inv/calsyn/zmp_shift.bag
  sha256: f1800376b88b29c4cd3977e3d11efda53a1ae532d43abb9e74b7fb2525b54af2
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
  iterations: 5
  windows: 5
  residuals: 9120
  cost_before: 3455627.447438402
  cost_after: 939408.1930393288
  wall_s: 79.0
