id: plate
description: a dinner plate
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.06, 0], [0.11, 0.018], [0.108, 0.021], [0.062, 0.007], [0, 0.007]]
    color: body
    material: ceramic
colors: {body: white}
instances:
  - textures: {body: [{pattern: stripes, axis: v, count: 1, width: 0.06, phase: -0.56, color: gold}]}
  - colors: {body: teal}
    scale: [0.8, 0.8, 1.0]
  - colors: {body: cream}
    scale: [1.15, 1.15, 1.2]
    textures: {body: [{pattern: checker, count_u: 24, count_v: 8, color: blue}]}
