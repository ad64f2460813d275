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
    - 0.8604589700698853
    sigma:
    - 0.00760538811369795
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
    - 0.8284531831741333
    sigma:
    - 0.0034959107563414514
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.05
    threshold_kind: relative
    meaning: factor on the knee servos' loops (as servo_hip)
  servo_ankle:
    value:
    - 1.1627600193023682
    sigma:
    - 0.013265116754588422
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
    - 0.6652309894561768
    sigma:
    - 0.02917609253830362
    identified: true
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.1
    threshold_kind: relative
    meaning: 'factor on the rubber soles'' pitch/roll stiffness (build_mjcf.py 1e6 N/m per foot: assumption)'
  ft_scale:
    value:
    - 1.3022743463516235
    sigma:
    - 0.0431439017717688
    identified: false
    unit: '1'
    start:
    - 1.0
    threshold_1sigma: 0.01
    threshold_kind: relative
    meaning: F/T scale of both feet, eq. (6.5) (1 = perfect calibration)
    not_identified_because: 1-sigma [0.033] (relative) above the threshold 0.01
  ft_offset:
    value:
    - 6.730551242828369
    - 10.113075256347656
    sigma:
    - 8.412165300054603
    - 7.867453645473011
    identified: false
    unit: N
    start:
    - 0.0
    - 0.0
    threshold_1sigma: 2.0
    threshold_kind: absolute
    meaning: F/T Fz offsets right, left (eq. (6.3) air wrench error)
    not_identified_because: 1-sigma [8.412 7.867] N above the threshold 2
  gyro_bias:
    value:
    - 0.0032656891271471977
    - -0.005315958522260189
    - 0.0005313862347975373
    sigma:
    - 0.0015544859653233809
    - 0.0016232975956962214
    - 0.0015412102905259623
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
    - -9.480035781860352
    sigma:
    - 0.7147100418013129
    identified: false
    unit: kg
    start:
    - 0.0
    threshold_1sigma: 0.5
    threshold_kind: absolute
    meaning: 'mass added to the pelvis/upper body (thesis 6.1: 48.5 kg weighed, URDF 42.5 kg)'
    not_identified_because: 1-sigma [0.715] kg above the threshold 0.5
  com_offset:
    value:
    - -0.005905510392040014
    - -0.011084712110459805
    - -0.009347107261419296
    sigma:
    - 0.0021580169776149855
    - 0.002563618766944107
    - 0.015868540084217012
    identified: false
    unit: m
    start:
    - 0.0
    - 0.0
    - 0.0
    threshold_1sigma: 0.003
    threshold_kind: absolute
    meaning: pelvis CoM shift, pelvis frame (randomize.ModelSpec range +-0.02 / 0.01 / 0.02 m)
    not_identified_because: 1-sigma [0.002 0.003 0.016] m above the threshold 0.003
not_identified:
- ft_scale
- ft_offset
- gyro_bias
- trunk_mass
- com_offset
residual_rms:
  normalised_before:
    q: 11.673267009191884
    ft: 7.4718471824562345
    gyro: 10.179089711269524
    accel: 8.779820143186999
    tilt: 1.5453137915574229
  normalised_after:
    q: 3.497344888968559
    ft: 2.022716384516294
    gyro: 2.690167758800836
    accel: 11.79120062410458
    tilt: 1.076289484834043
  si_before:
    q: 0.0011673267009191884
    ft_force_N: 11.894829459320471
    ft_torque_Nm: 2.8984930260456423
    gyro: 0.02035817942253905
    accel: 0.17559640286373998
    tilt: 0.0030906275831148458
  si_after:
    q: 0.0003497344888968559
    ft_force_N: 6.249747020259269
    ft_torque_Nm: 0.47862472076205
    gyro: 0.005380335517601673
    accel: 0.23582401248209156
    tilt: 0.002152578969668086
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
- 1.6401345681102877
- 1.4274623863645444
- 1.3625621116298194
- 1.119740442053984
- 1.050289294644572
- 1.0000115515119252
- 0.9999485703112917
- 0.9861964279700111
- 0.9388719277994491
- 0.8715800638297648
- 0.4972028997608746
- 0.36891336609526765
- 0.19584105970435803
- 0.1533313556231606
autocorr_ticks: 8.468626839855578
latency_costs:
  0: 246844.86601513132
  1: 90785.14007408678
  2: 224494.94807074923
  3: 648003.1283284185
logs:
- path: /tmp/inv/calsyn/squat.bag
  sha256: 829da8fdf199164a09e724c72aa4802f3dcb70d8878a7d643862bbceb741bec2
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
  cost_before: 406409.6113383055
  cost_after: 90785.14007408678
  wall_s: 207.9
