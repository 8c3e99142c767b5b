id: vase
description: a flower vase
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.04, 0], [0.055, 0.06], [0.035, 0.16], [0.03, 0.2], [0.036, 0.22], [0.031, 0.22], [0.026, 0.2], [0.026, 0.02], [0, 0.02]]
    color: body
    material: ceramic
colors: {body: teal}
instances:
  - {}
  - colors: {body: white}
    scale: [1.2, 1.2, 0.7]
    textures: {body: [{pattern: stripes, axis: u, count: 16, width: 0.3, color: blue}]}
