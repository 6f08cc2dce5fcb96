# The thesis's chapter-8.3 runs as its author set them up (his Simulink files, folder 8_3_simulation):
# the CTC was run once along the undisturbed reference and its rest-length history of all 18 cables is
# replayed open loop; the IFF strokes of the mid cables 7-12 act in series with the replayed rest
# lengths, behind the force sensor's 5 Hz high-pass, g = 70 m/s, no stroke limit. Copy this file, edit,
# run with
#   tensdrake simulate manipulator --scenario FILE.yaml --out DIR
# The CTC in feedback on the 12 spool cables (what ch. 8.1's text describes) is preset 'thesis-ctc'
# (with the piezo's +-60 um) and 'thesis-ctc-unlimited' (without).
# Every key is checked when loaded (an unknown key is an error); units SI.
structure: manipulator
bilateral: true            # the thesis's cables push (no slack logic); needed at the manipulator's home
duration: 1.5
controller: ctc+iff        # the replayed CTC history on all 18 cables, decentralised IFF on cables 7-12
disturbance: none          # the thesis ran 'noise' (Table 19) and 'pulse': --disturbance noise|pulse
plant:
  time_step: 0.0001        # s: below the explicit stability limit of the stiff cables (~1.5e-4 s); the
                           # author's solver was variable-step with a 1 ms largest step
ctc:
  kp: 300.0                # Table 14 (the law whose history is replayed)
  ki: 0.0
  kd: 0.0
  cables: []               # every cable: the author's history holds all 18 rest lengths
  drive_loop_cables: true  # the loop cables' rest lengths replayed too, their strokes act in series
  sample_period: 0.001     # s: the history's grid (linear between samples, as Simulink's From Workspace)
  hold: rate
  invert_at: reference
  loop_strokes: ignored
  replay: true             # the law along the reference, applied open loop (no feedback of the state)
loop: !IffLoop
  gains: [70.0]            # m/s, g_mod of ch. 8.3
  cables: [7, 8, 9, 10, 11, 12]
  normaliser: k_s          # C0 = g / (s k_s), Table 17
  convention: dissipative  # 'thesis' = eq. 3.30 as printed, which destabilises (docs/thesis.md, errata)
sensor:
  highpass_hz: 5.0         # ch. 8.3: 2nd-order high-pass, the piezo sensor's DC rejection
  highpass_zeta: 1.0
  range_N: 0.0             # no clip in the thesis's model
  noise_rms_N: 0.0
piezo:
  half_range: 0.0          # no stroke limit in the thesis's model
  bandwidth_hz: 0.0
log_period: 0.001
seed: 0
note: "thesis preset (the author's set-up): bilateral cables, the CTC's rest-length history of all 18 cables replayed open loop, IFF g = 70 on cables 7-12 with the 5 Hz high-pass, no stroke limit"
