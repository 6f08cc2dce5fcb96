# A physically possible version of the chapter-8 closed loop: tension-only cables, the APA120ML's
# stroke range, the ICP 208C02's measurement range, the CTC through the tension-bounded QP.
# The structure is 'manipulator-prestressed' (tensegrity catalog): the thesis geometry has no
# self-stress, so tension-only cables cannot hold its home pose; this variant (another home pose, five
# added spool cables, every cable >= 100 N along the motion) can. Its motion is the thesis's motion in
# joint space from its own home, at the full amplitude (the thesis's cable-length command started from
# another home is another motion, which can pass a fold of the length map: docs/guide/prestressed.md).
# The 100 N floor: the CTC tracks to ~0.3 mm, which moves a stiff cable's tension by tens of N (a 10 N
# design went slack). The plant step is 5e-5 s: at 1e-4 s the CTC-closed loop of this stiffer structure (modes to ~12e3 rad/s) is unstable.
# The CTC drives all 23 cables: without the six loop cables 17 tensions cannot produce 18 generalised
# forces; the loop cables' rest lengths are commanded too (a spool or mount offset), their piezo strokes
# act on top.
structure: manipulator-prestressed
bilateral: false
duration: 1.5
controller: ctc+iff
disturbance: none
plant:
  time_step: 0.00005
ctc:
  kp: 300.0
  ki: 0.0
  kd: 0.0
  cables: []               # every cable (drive_loop_cables), also with --controller ctc alone
  sample_period: 0.001
  hold: rate
  invert_at: reference
  replay: false
  t_min: 100.0             # N: every cable kept taut by the allocation (QP over self-stress), the design's floor
  t_max: 0.0               # 0 = no upper bound
  amplitude: 1.0           # x the thesis motion (joint space from this home: top 0.34 m sideways at the peak)
  drive_loop_cables: true
loop: !IffLoop
  gains: [70.0]
  cables: [7, 8, 9, 10, 11, 12]
  normaliser: k_s
  convention: dissipative
sensor:
  highpass_hz: 5.0
  highpass_zeta: 1.0
  start: settled           # at steady state for the home tensions (else the IFF integrates them: 60 um)
  range_N: 444.8           # +-444.8 N (889.6 N peak to peak, Table 2)
  noise_rms_N: 0.004       # broadband resolution, Table 2
piezo:
  half_range: 6.0e-5       # +-60 um about mid-stroke (nominal stroke 120 um, Table 7)
  bandwidth_hz: 0.0
log_period: 0.001
seed: 0
note: "physical preset: tension-only cables, stroke and sensor ranges, tension-bounded CTC allocation"
