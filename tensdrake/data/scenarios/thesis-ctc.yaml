# The chapter-8 closed loop as ch. 8.1's text describes it: the CTC in feedback on the 12 spool cables
# (the author's own runs replayed the CTC's rest lengths open loop on all 18: preset 'thesis'). Copy
# this file, edit, run with
#   tensdrake simulate manipulator --scenario FILE.yaml --out DIR
# The piezo stroke is limited to the APA120ML's +-60 um. Without the limit (preset
# 'thesis-ctc-unlimited') this set-up collapses at the cycle's peak: the IFF behind the high-pass
# answers the mid cables' tension swing there with strokes of 130-320 um and pushes the structure over
# the fold (docs/guide/station.md, "Why the feedback set-up collapsed").
# Every key is checked when loaded (an unknown key is an error); units SI.
structure: manipulator
bilateral: true            # the thesis's cables push (no slack logic); needed at the manipulator's home
duration: 1.5
controller: ctc+iff        # CTC on the 12 spool cables, decentralised IFF on the mid cables 7-12
disturbance: none          # the thesis ran 'noise' (Table 19); here the CTC alone already collapses under it
                           # at the fold (73-75 mm, two realisations): docs/guide/station.md. '--disturbance noise' runs it
plant:
  time_step: 0.0001        # s: below the explicit stability limit of the stiff cables (~1.5e-4 s)
ctc:
  kp: 300.0                # Table 14
  ki: 0.0
  kd: 0.0
  cables: [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18]   # the complement of the loop's (ch. 8.1), also with
                           # --controller ctc alone: the thesis's open loop holds the idle piezo cables
  sample_period: 0.001     # s; 0 = continuous (the thesis's Simulink model was continuous)
  hold: rate               # the spool speed is held between samples (rest lengths held: 'value')
  invert_at: reference
  loop_strokes: ignored    # 'compensated': the CTC counts the IFF strokes (does not prevent the collapse)
  replay: false
loop: !IffLoop
  gains: [70.0]            # m/s, g_mod of ch. 8.3 (the H-inf optimum 25.58e3 collapsed the structure);
                           # without the stroke limit the largest gain whose strokes along the motion stay
                           # within 60 um is 31.8 (tensdrake tune ... --trajectory-stroke 60)
  cables: [7, 8, 9, 10, 11, 12]
  normaliser: k_s          # C0 = g / (s k_s), Table 17
  convention: dissipative  # 'thesis' = eq. 3.30 as printed, which destabilises (docs/thesis.md, errata)
sensor:
  highpass_hz: 5.0         # ch. 8.3: 2nd-order high-pass, the piezo sensor's DC rejection
  highpass_zeta: 1.0
  range_N: 0.0             # no clip in the thesis's model
  noise_rms_N: 0.0
piezo:
  half_range: 6.0e-5       # m: +-60 um about mid-stroke (Table 7); the thesis's model had none (0 = off)
  bandwidth_hz: 0.0
log_period: 0.001
seed: 0
note: "thesis-ctc preset: bilateral cables, CTC Kp = 300 in feedback on 12 cables, IFF g = 70 with the 5 Hz high-pass, strokes within +-60 um"
