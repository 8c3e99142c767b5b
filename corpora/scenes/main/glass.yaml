id: glass
description: a drinking glass (partly invisible to the depth camera)
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.03, 0], [0.034, 0.11], [0.031, 0.11], [0.027, 0.008], [0, 0.008]]
    color: tint
    material: glass
colors: {tint: glass_tint}
instances:
  - {}
  - colors: {tint: light_grey}
    scale: [1.2, 1.2, 0.7]
