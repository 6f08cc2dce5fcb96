# A 4-strut square prism with plates: the lower plate is welded to the ground, the struts stand on it
# on ball joints, the upper plate hangs from the strut tops on 8 cables (hangers) and is tied down to
# the strut feet by 4 (ties); the 4 verticals carry piezo stacks. Prestress: the symmetric self-stress
# (verticals 120 N). Written for tensdrake's tests from the structure template.
name: prism4-plated
nodes:
- name: b1
  position: [0.2, 0.0, 0.0]
- name: b2
  position: [1.2246467991473533e-17, 0.2, 0.0]
- name: b3
  position: [-0.2, 2.4492935982947065e-17, 0.0]
- name: b4
  position: [-3.6739403974420595e-17, -0.2, 0.0]
- name: t1
  position: [-0.1414213562373095, 0.14142135623730953, 0.4]
- name: t2
  position: [-0.14142135623730953, -0.1414213562373095, 0.4]
- name: t3
  position: [0.14142135623730948, -0.14142135623730953, 0.4]
- name: t4
  position: [0.14142135623730953, 0.14142135623730948, 0.4]
- name: u1
  position: [-0.10606601717798211, 0.10606601717798213, 0.3]
- name: u2
  position: [-0.10606601717798216, -0.10606601717798211, 0.3]
- name: u3
  position: [0.1060660171779821, -0.10606601717798216, 0.3]
- name: u4
  position: [0.10606601717798216, 0.1060660171779821, 0.3]
struts:
- name: S1
  nodes: [b1, t1]
  diameter: 0.01
  density: 2700.0
- name: S2
  nodes: [b2, t2]
  diameter: 0.01
  density: 2700.0
- name: S3
  nodes: [b3, t3]
  diameter: 0.01
  density: 2700.0
- name: S4
  nodes: [b4, t4]
  diameter: 0.01
  density: 2700.0
cables:
- name: C1
  nodes: [b1, t4]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 120.0
  actuation: piezo
  piezo: {stiffness: 11860000.0, rest_length: 0.061, stroke_min: -6.0e-05, stroke_max: 6.0e-05}
  group: vertical
- name: C2
  nodes: [b2, t1]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 120.0
  actuation: piezo
  piezo: {stiffness: 11860000.0, rest_length: 0.061, stroke_min: -6.0e-05, stroke_max: 6.0e-05}
  group: vertical
- name: C3
  nodes: [b3, t2]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 120.0
  actuation: piezo
  piezo: {stiffness: 11860000.0, rest_length: 0.061, stroke_min: -6.0e-05, stroke_max: 6.0e-05}
  group: vertical
- name: C4
  nodes: [b4, t3]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 120.0
  actuation: piezo
  piezo: {stiffness: 11860000.0, rest_length: 0.061, stroke_min: -6.0e-05, stroke_max: 6.0e-05}
  group: vertical
- name: C5
  nodes: [t1, u2]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 71.13
  group: hanger
- name: C6
  nodes: [t2, u3]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 71.13
  group: hanger
- name: C7
  nodes: [t3, u4]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 71.13
  group: hanger
- name: C8
  nodes: [t4, u1]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 71.13
  group: hanger
- name: C9
  nodes: [t1, u4]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 115.0
  group: hanger
- name: C10
  nodes: [t2, u1]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 115.0
  group: hanger
- name: C11
  nodes: [t3, u2]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 115.0
  group: hanger
- name: C12
  nodes: [t4, u3]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 115.0
  group: hanger
- name: C13
  nodes: [u1, b1]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 101.73
  group: tie
- name: C14
  nodes: [u2, b2]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 101.73
  group: tie
- name: C15
  nodes: [u3, b3]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 101.73
  group: tie
- name: C16
  nodes: [u4, b4]
  specific_stiffness: 179000.0
  specific_damping: 17.0
  prestress: 101.73
  group: tie
platforms:
- name: lower
  shape: disk
  width: 0.5
  thickness: 0.01
  density: 2700.0
  position: [0.0, 0.0, -0.005]
  attachments: [b1, b2, b3, b4]
- name: upper
  shape: disk
  width: 0.3
  thickness: 0.01
  density: 2700.0
  position: [0.0, 0.0, 0.3]
  attachments: [u1, u2, u3, u4]
joints:
- {name: base, kind: weld, child: lower}
- {name: top, kind: free, child: upper}
- {name: J1, kind: ball, child: S1, parent: lower, node: b1}
- {name: J2, kind: ball, child: S2, parent: lower, node: b2}
- {name: J3, kind: ball, child: S3, parent: lower, node: b3}
- {name: J4, kind: ball, child: S4, parent: lower, node: b4}
loops: []
gravity: [0.0, 0.0, -9.80665]
planar: false
description: '4-strut square prism: lower plate welded, upper plate free on 8 hangers and 4 ties, 4 piezo verticals'
