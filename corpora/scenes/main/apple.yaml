id: apple
description: a round apple with a stem
parts:
  fruit:
    shape: ellipsoid
    radii: [0.037, 0.037, 0.033]
    color: peel
    material: fruit
    texture:
      - {pattern: gradient, v0: 0.5, v1: 1.0, color: blush}
      - {pattern: noise, scale: 24, amount: 0.18, seed: 5}
  stem:
    shape: cylinder
    radius: 0.0025
    height: 0.018
    position: [0.002, 0, 0.037]
    rotation: [10, 0, 0]
    color: brown
    material: matte
colors: {peel: red, blush: dark_red}
instances:
  - {}
  - colors: {peel: lime, blush: green}
    scale: [1.1, 1.1, 1.05]
  - colors: {peel: yellow, blush: red}
    scale: [0.9, 0.9, 0.95]
