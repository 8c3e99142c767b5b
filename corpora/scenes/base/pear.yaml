id: pear
description: a pear
parts:
  fruit:
    shape: lathe
    profile: [[0, 0], [0.025, 0.005], [0.036, 0.03], [0.03, 0.06], [0.019, 0.08], [0.013, 0.095], [0, 0.1]]
    color: peel
    material: fruit
    texture: [{pattern: noise, scale: 40, amount: 0.2, seed: 31}]
  stem: {shape: cylinder, radius: 0.002, height: 0.02, position: [0, 0, 0.105], color: brown, material: matte}
colors: {peel: lime}
instances:
  - {}
  - colors: {peel: yellow}
    scale: [1.1, 1.1, 0.9]
