id: stapler
description: a desk stapler
parts:
  base:
    shape: box
    size: [0.035, 0.15, 0.012]
    color: base
    material: plastic
  arm:
    shape: box
    size: [0.032, 0.14, 0.022]
    position: [0, 0.003, 0.022]
    rotation: [3, 0, 0]
    color: arm
    material: glossy
  hinge:
    shape: cylinder
    radius: 0.01
    height: 0.034
    position: [0, -0.065, 0.018]
    rotation: [0, 90, 0]
    color: base
    material: metal
colors: {base: black, arm: red}
instances:
  - {}
  - colors: {base: dark_grey, arm: blue}
    scale: [1.1, 0.85, 1.1]
