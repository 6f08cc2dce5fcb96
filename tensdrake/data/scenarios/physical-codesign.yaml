# The `physical` set-up with the vibration loop co-designed for it: the scenario
#   tensdrake codesign manipulator-prestressed --seeds 3 --workers 2 --json --out DIR
# writes (DIR/scenario.yaml, unchanged below these comments). The search chose the piezo cables C1, C4, C5, C11,
# C16, C18 (the stacks moved there; the mid cables 7-12 become spool cables), one IFF gain per loop
# (4.5-7.5 m/s), the force sensor's high-pass at 11.9 Hz and the stroke-limited IFF (ctc+siff: the
# integrator leaks at 0.064 Hz and is pulled back to the applied stroke while the piezo clips), at the
# structure's own 100 N prestress floor, on the linear plants along the motion with the +-60 um stroke,
# the sensor's +-444.8 N and stability at twice the gains as constraints. Measured in the station, and
# what limits it: docs/guide/prestressed.md ("Co-design").
structure: manipulator-prestressed
bilateral: false
duration: 1.5
controller: ctc+siff
disturbance: none
plant:
  time_step: 5.0e-05
  use_sampled_output_ports: false
  penetration_allowance: 0.001
  stiction_tolerance: 0.0001
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: lagged
  sap_near_rigid_threshold: 1.0
  contact_surface_representation: polygon
  adjacent_bodies_collision_filters: true
simulator:
  integration_scheme: runge_kutta3
  max_step_size: 0.1
  accuracy: 0.0001
  use_error_control: true
  start_time: 0.0
  target_realtime_rate: 0.0
ctc:
  kp: 300.0
  ki: 0.0
  kd: 0.0
  cables: []
  sample_period: 0.001
  hold: rate
  invert_at: reference
  loop_strokes: ignored
  replay: false
  t_min: 100.0
  t_max: 0.0
  amplitude: 1.0
  drive_loop_cables: true
motion:
  kind: thesis
  start: 0.5
  period: 1.0
  cycles: 1.0
  cables: []
  coordinates: []
  body: ''
  amplitudes: []
loop: !SiffLoop
  gains: [5.537715330323401, 4.891359503962318, 6.150452616668573, 7.50737905748675,
    5.687081065193039, 4.504443230668347]
  cables: [1, 4, 5, 11, 16, 18]
  normaliser: k_s
  leak_hz: 0.06360544359110598
  tracking_hz: 200.0
sensor:
  highpass_hz: 11.918713233592927
  highpass_zeta: 1.0
  range_N: 444.8
  noise_rms_N: 0.004
  noise_period: 0.0001
  sensitivity_V_per_N: 0.011241
  seed: 1
  start: settled
piezo:
  half_range: 6.0e-05
  mid_stroke: 0.0
  bandwidth_hz: 0.0
  stroke_rate_c: 10000.0
top_wrench:
  filter_tau: 0.0
disturbed_body: ''
base_motion:
  filter_tau: 0.001
  drive_frequency: 5000000.0
piezo_cables: [1, 4, 5, 11, 16, 18]
rest_lengths: []
initial_q: []
initial_v: []
log_period: 0.001
seed: 0
faults:
  cable_snaps: []
  sensors: []
  piezos: []
monitor:
  enabled: true
  check_period: 0.0
  max_pose_error_m: 0.05
  max_pose_error_deg: 30.0
  max_slack_m: 0.002
  energy_growth: 10.0
  energy_floor_J: 1.0
note: 'co-design: loops on 1,4,5,11,16,18, prestress floor 100 N'
