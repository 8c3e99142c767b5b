id: toothbrush
description: a toothbrush lying on the table
parts:
  handle:
    shape: capsule
    radius: 0.0065
    length: 0.15
    position: [0, -0.02, 0.0065]
    rotation: [90, 0, 0]
    color: handle
    material: plastic
    texture: [{pattern: stripes, axis: v, count: 3, width: 0.2, color: grip}]
  head:
    shape: box
    size: [0.011, 0.028, 0.005]
    position: [0, 0.07, 0.008]
    color: handle
    material: plastic
  bristles:
    shape: box
    size: [0.01, 0.025, 0.011]
    position: [0, 0.07, 0.016]
    color: bristle
    material: matte
colors: {handle: blue, grip: white, bristle: white}
instances:
  - {}
  - colors: {handle: green, grip: lime, bristle: light_blue}
    scale: [1.0, 1.1, 1.1]
