# A tensegrity structure for tensdrake: a 3-strut prism on ground ball joints.
#
# Copy this file, change it, and give its path wherever a command takes a STRUCTURE
# (tensdrake info FILE, statics FILE, modes FILE, simulate FILE ...). Every key, its unit and
# its default: docs/structure_schema.md (or `tensdrake export --schema`).
# Units are SI: m, kg, N, s, rad. z points up; gravity defaults to -9.80665 m/s^2 along z.
#
# This one: three struts whose lower ends sit on ball joints fixed to the ground, three ground
# cables C1-C3 (both ends fixed: they carry their own tension and never act on the structure),
# three top cables C4-C6 and three vertical cables C7-C9 with a piezo stack each (the loops of
# integral force feedback). The prestress is the prism's self-stress (top 39.9 N, verticals
# 67.0 N for a strut compression of 100 N); under gravity the top sags a little: `tensdrake
# settle FILE --out settled.yaml` finds where it comes to rest and writes it back.
name: prism3
description: 3-strut prism on ground ball joints, 3 piezo verticals (the tensdrake template)

nodes:                      # name and position (m), world frame
- {name: b1, position: [0.25, 0.0, 0.0]}
- {name: b2, position: [-0.125, 0.216506, 0.0]}
- {name: b3, position: [-0.125, -0.216506, 0.0]}
- {name: t1, position: [0.216506, 0.125, 0.4]}
- {name: t2, position: [-0.216506, 0.125, 0.4]}
- {name: t3, position: [0.0, -0.25, 0.4]}

struts:                     # rigid bars; mass from density x volume (or give mass: kg)
- {name: S1, nodes: [b1, t2], diameter: 0.01, density: 2700.0}
- {name: S2, nodes: [b2, t3], diameter: 0.01, density: 2700.0}
- {name: S3, nodes: [b3, t1], diameter: 0.01, density: 2700.0}

cables:
# specific_stiffness k_s = EA (N), specific_damping b_s (N s): a cable of rest length L0 has
# stiffness k_s / L0 and damping b_s / L0. prestress (N) is the tension at the positions above;
# the rest length follows (or give rest_length: m instead). group is a free label.
- {name: C1, nodes: [b1, b2], specific_stiffness: 179.0e3, specific_damping: 17.0, prestress: 39.866, group: ground}
- {name: C2, nodes: [b2, b3], specific_stiffness: 179.0e3, specific_damping: 17.0, prestress: 39.866, group: ground}
- {name: C3, nodes: [b3, b1], specific_stiffness: 179.0e3, specific_damping: 17.0, prestress: 39.866, group: ground}
- {name: C4, nodes: [t1, t2], specific_stiffness: 179.0e3, specific_damping: 17.0, prestress: 39.866, group: top}
- {name: C5, nodes: [t2, t3], specific_stiffness: 179.0e3, specific_damping: 17.0, prestress: 39.866, group: top}
- {name: C6, nodes: [t3, t1], specific_stiffness: 179.0e3, specific_damping: 17.0, prestress: 39.866, group: top}
# actuation: passive (default), spool (commanded rest length: computed-torque control) or piezo
# (a spool plus a piezo stack in series: stiffness N/m, rest_length m, stroke limits m).
- name: C7
  nodes: [b1, t1]
  specific_stiffness: 179.0e3
  specific_damping: 17.0
  prestress: 67.041
  actuation: piezo
  piezo: {stiffness: 11.86e6, rest_length: 0.061, stroke_min: -60.0e-6, stroke_max: 60.0e-6}
  group: vertical
- name: C8
  nodes: [b2, t2]
  specific_stiffness: 179.0e3
  specific_damping: 17.0
  prestress: 67.041
  actuation: piezo
  piezo: {stiffness: 11.86e6, rest_length: 0.061, stroke_min: -60.0e-6, stroke_max: 60.0e-6}
  group: vertical
- name: C9
  nodes: [b3, t3]
  specific_stiffness: 179.0e3
  specific_damping: 17.0
  prestress: 67.041
  actuation: piezo
  piezo: {stiffness: 11.86e6, rest_length: 0.061, stroke_min: -60.0e-6, stroke_max: 60.0e-6}
  group: vertical

# platforms: rigid plates (shape hexagon, triangle or disk; width m, thickness m, density
# kg/m^3, position m and rpy rad of the plate's centre, attachments = nodes fixed to it).
platforms: []

joints:
# Every strut and platform hangs on exactly one joint (a tree rooted at the world).
# kind: weld, ball, universal, revolute, ball_on_line, ball_on_plane or free; node = the joint
# point (an end of the strut); parent defaults to world; damping N m s/rad (default 0).
- {name: J1, kind: ball, child: S1, node: b1}
- {name: J2, kind: ball, child: S2, node: b2}
- {name: J3, kind: ball, child: S3, node: b3}
