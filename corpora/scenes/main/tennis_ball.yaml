id: tennis_ball
description: a felt tennis ball with its seam
parts:
  ball:
    shape: sphere
    radius: 0.033
    color: felt
    material: fabric
    texture: [{pattern: noise, scale: 120, amount: 0.15, seed: 3}]
  seam:
    shape: torus
    radius: 0.0332
    tube: 0.0016
    rotation: [65, 20, 0]
    color: white
    material: fabric
colors: {felt: lime}
instances:
  - {}
  - colors: {felt: pink}
    scale: 0.95
