# The chapter-8 closed loop with the CTC in feedback on the 12 spool cables (as ch. 8.1's text
# describes it; the author's own runs replayed the CTC's rest lengths open loop: preset 'thesis'), the
# thesis's IFF and no stroke limit. Copy this file, edit, run with
#   tensdrake simulate manipulator --scenario FILE.yaml --out DIR
# This set-up leaves the trajectory after the cycle's peak (t ~ 1.0 s; the monitor stops it at 1.26 s,
# 37 mm and the platform turned 30 deg): the IFF behind the high-pass answers the
# mid cables' tension swing there with strokes of 130-320 um and pushes the structure over the fold
# (docs/guide/station.md, "Why the feedback set-up collapsed"). Preset 'thesis-ctc' limits the strokes to the piezo's
# +-60 um and holds.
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
  half_range: 0.0          # no stroke saturation in the thesis's model
  bandwidth_hz: 0.0
log_period: 0.001
seed: 0
note: "thesis-ctc-unlimited preset: bilateral cables, CTC Kp = 300 in feedback on 12 cables, IFF g = 70 with the 5 Hz high-pass, no stroke limit (collapses)"
