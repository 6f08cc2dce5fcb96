# A physically possible version of the chapter-8 closed loop: tension-only cables, the APA120ML's
# stroke range, the ICP 208C02's measurement range, the CTC through the tension-bounded QP.
# The structure is 'manipulator-prestressed' (tensegrity catalog): the thesis geometry has no
# self-stress, so tension-only cables cannot hold its home pose; this variant (another home pose, five
# added spool cables, every cable >= 10 N at home) can. Its motion is the thesis's cable-length command
# from its own home; the CTC drives every cable but the loop cables 7-12 (the added ones too).
structure: manipulator-prestressed
bilateral: false
duration: 1.5
controller: ctc+iff
disturbance: none
plant:
  time_step: 0.0001
ctc:
  kp: 300.0
  ki: 0.0
  kd: 0.0
  cables: [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23]   # all but the loop's, also
                           # with --controller ctc alone (the open loop holds the idle piezo cables)
  sample_period: 0.001
  hold: rate
  invert_at: reference
  replay: false
  t_min: 5.0               # N: every driven cable kept taut by the allocation (QP over self-stress)
  t_max: 0.0               # 0 = no upper bound
loop:
  gains: [70.0]
  cables: [7, 8, 9, 10, 11, 12]
  normaliser: k_s
  convention: dissipative
sensor:
  highpass_hz: 5.0
  highpass_zeta: 1.0
  range_N: 444.8           # +-444.8 N (889.6 N peak to peak, Table 2)
  noise_rms_N: 0.004       # broadband resolution, Table 2
piezo:
  half_range: 6.0e-5       # +-60 um about mid-stroke (nominal stroke 120 um, Table 7)
  bandwidth_hz: 0.0
log_period: 0.001
seed: 0
note: "physical preset: tension-only cables, stroke and sensor ranges, tension-bounded CTC allocation"
