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
    - 0.8581966757774353
    sigma:
    - 0.002152146099179468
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
    - 0.8284285664558411
    sigma:
    - 0.0009895080130795752
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the knee servos' loops (as servo_hip)
  servo_ankle:
    value:
    - 1.1566447019577026
    sigma:
    - 0.003707594776663568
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
    - 0.7062822580337524
    sigma:
    - 0.008683598912256688
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.1
    threshold_kind: relative
    meaning: 'factor on the rubber soles'' pitch/roll stiffness (build_mjcf.py 1e6 N/m per foot: assumption)'
  ft_scale:
    value:
    - 1.2589046955108643
    sigma:
    - 0.012131625667704878
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.01
    threshold_kind: relative
    meaning: F/T scale of both feet, eq. (6.5) (1 = perfect calibration)
  ft_offset:
    value:
    - 1.1500301361083984
    - 11.373311996459961
    sigma:
    - 2.4648672315527835
    - 2.299962535871947
    identified: false
    unit: N
    start:
    - 0.0
    - 0.0
    threshold_1sigma: 2.0
    threshold_kind: absolute
    meaning: F/T Fz offsets right, left (eq. (6.3) air wrench error)
    not_identified_because: 1-sigma [2.465 2.3  ] N above the threshold 2
  gyro_bias:
    value:
    - 0.0031108567491173744
    - -0.005422581452876329
    - 0.0007056609611026943
    sigma:
    - 0.0004405010059144852
    - 0.00046071351929151156
    - 0.0004367537485842361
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
    - -7.911501884460449
    sigma:
    - 0.21425302003835472
    identified: true
    unit: kg
    start:
    - 0.0
    threshold_1sigma: 0.5
    threshold_kind: absolute
    meaning: 'mass added to the pelvis/upper body (thesis 6.1: 48.5 kg weighed, URDF 42.5 kg)'
  com_offset:
    value:
    - -0.002128275576978922
    - -0.013730981387197971
    - -0.020159481093287468
    sigma:
    - 0.0005644241744960483
    - 0.0006812266157566521
    - 0.004509929586709444
    identified: false
    unit: m
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.003
    threshold_kind: absolute
    meaning: pelvis CoM shift, pelvis frame (randomize.ModelSpec range +-0.02 / 0.01 / 0.02 m)
    not_identified_because: 1-sigma [0.001 0.001 0.005] m above the threshold 0.003
not_identified:
- ft_offset
- com_offset
residual_rms:
  normalised_before:
    q: 11.622894919266448
    ft: 7.635171164045917
    gyro: 10.414390838127822
    accel: 8.880036677853617
    tilt: 1.7624031965655165
  normalised_after:
    q: 3.3018508046288937
    ft: 2.0964888794439056
    gyro: 2.5397410498901336
    accel: 8.725397854943182
    tilt: 0.9772183850515385
  si_before:
    q: 0.0011622894919266448
    ft_force_N: 11.863926570016805
    ft_torque_Nm: 2.975994475676158
    gyro: 0.020828781676255646
    accel: 0.17760073355707237
    tilt: 0.0035248063931310326
  si_after:
    q: 0.0003301850804628894
    ft_force_N: 5.6789884955332415
    ft_torque_Nm: 0.5989253153387052
    gyro: 0.005079482099780267
    accel: 0.17450795709886366
    tilt: 0.001954436770103077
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
- 1.6447217352773678
- 1.4213190273750624
- 1.358437067272796
- 1.1225857168136086
- 1.048894515923118
- 1.0000391773544308
- 0.9999421076392535
- 0.9851701066970461
- 0.9373494957218736
- 0.8728781226602831
- 0.5018474861346915
- 0.3802685955615662
- 0.19887639234166862
- 0.14813183778814082
latency_costs:
  0: 215065.75102786458
  1: 61742.630587176136
  2: 196345.34185983715
  3: 620753.9966239836
logs:
- path: experiments/results/calibrate_synthetic/squat.bag
  sha256: 186e2400dfdcf31b9d084fa68269a72d4ca5cf4341b7cc6bbda0c57e13b27802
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
  iterations: 4
  windows: 5
  residuals: 9120
  cost_before: 411654.8826372344
  cost_after: 61742.630587176136
  wall_s: 231.3
