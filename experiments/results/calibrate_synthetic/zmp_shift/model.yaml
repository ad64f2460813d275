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
    - 0.8561712503433228
    sigma:
    - 0.005800803670463852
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
    - 0.7551711201667786
    sigma:
    - 0.005908408605710042
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the knee servos' loops (as servo_hip)
  servo_ankle:
    value:
    - 1.1340343952178955
    sigma:
    - 0.00858488157976463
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
    - 1.269621729850769
    sigma:
    - 0.021739672186863672
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.1
    threshold_kind: relative
    meaning: 'factor on the rubber soles'' pitch/roll stiffness (build_mjcf.py 1e6 N/m per foot: assumption)'
  ft_scale:
    value:
    - 1.0874905586242676
    sigma:
    - 0.01076970486444683
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.01
    threshold_kind: relative
    meaning: F/T scale of both feet, eq. (6.5) (1 = perfect calibration)
  ft_offset:
    value:
    - 26.60831642150879
    - -4.8718671798706055
    sigma:
    - 3.0343343316372495
    - 3.146617020202982
    identified: false
    unit: N
    start:
    - 0.0
    - 0.0
    threshold_1sigma: 2.0
    threshold_kind: absolute
    meaning: F/T Fz offsets right, left (eq. (6.3) air wrench error)
    not_identified_because: 1-sigma [3.034 3.147] N above the threshold 2
  gyro_bias:
    value:
    - 0.004629943985491991
    - -0.008528484031558037
    - 0.00797573383897543
    sigma:
    - 0.0017975895907070328
    - 0.0018115262992991123
    - 0.001761757808450453
    identified: false
    unit: rad/s
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.001
    threshold_kind: absolute
    meaning: 'gyro bias, imu_link axes (MicroStrain: none by default, jaxwalk.sensors)'
    not_identified_because: 1-sigma [0.002 0.002 0.002] rad/s above the threshold 0.001
  trunk_mass:
    value:
    - -2.7433407306671143
    sigma:
    - 0.394256902561928
    identified: true
    unit: kg
    start:
    - 0.0
    threshold_1sigma: 0.5
    threshold_kind: absolute
    meaning: 'mass added to the pelvis/upper body (thesis 6.1: 48.5 kg weighed, URDF 42.5 kg)'
  com_offset:
    value:
    - 0.006415955256670713
    - 0.007392134517431259
    - 0.028966490179300308
    sigma:
    - 0.0006702328987994151
    - 0.0008560196967421546
    - 0.0033788460952610838
    identified: false
    unit: m
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.003
    threshold_kind: absolute
    meaning: pelvis CoM shift, pelvis frame (randomize.ModelSpec range +-0.02 / 0.01 / 0.02 m)
    not_identified_because: 1-sigma [0.001 0.001 0.003] m above the threshold 0.003
not_identified:
- ft_offset
- gyro_bias
- com_offset
residual_rms:
  normalised_before:
    q: 17.847988921751455
    ft: 29.38296310467386
    gyro: 46.9171803766567
    accel: 32.852811927478406
    tilt: 3.9781349358359854
  normalised_after:
    q: 8.770709045580544
    ft: 14.514192294015347
    gyro: 26.56552451194745
    accel: 20.781463346353902
    tilt: 2.092509146462451
  si_before:
    q: 0.0017847988921751454
    ft_force_N: 58.972839734730385
    ft_torque_Nm: 9.312851346283264
    gyro: 0.0938343607533134
    accel: 0.6570562385495682
    tilt: 0.00795626987167197
  si_after:
    q: 0.0008770709045580543
    ft_force_N: 28.322225235471745
    ft_torque_Nm: 4.304651716519077
    gyro: 0.0531310490238949
    accel: 0.415629266927078
    tilt: 0.004185018292924901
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
- 1.7553655398501662
- 1.3083877202441858
- 1.1728244560489498
- 1.1195238091258548
- 1.0140830563541483
- 1.0005310502753852
- 0.9825085325729291
- 0.9584548897805734
- 0.9141855078573006
- 0.8202030089275917
- 0.6969292311291662
- 0.6447876301798212
- 0.4662211000235139
- 0.19309411453857117
latency_costs:
  0: 1361022.6148402803
  1: 979410.9643725567
  2: 1395672.9469423164
  3: 2016759.3082848135
logs:
- path: experiments/results/calibrate_synthetic/zmp_shift.bag
  sha256: ad38726de1131e5955675a3b87c0acb59112fc1622a40b33a35c6534f9cd5a65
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
  cost_before: 3428001.241846364
  cost_after: 979410.9643725567
  wall_s: 109.5
