id: orange
description: an orange (citrus fruit)
parts:
  fruit:
    shape: sphere
    radius: 0.04
    color: peel
    material: fruit
    texture: [{pattern: noise, scale: 90, amount: 0.22, seed: 8}]
  stem:
    shape: cylinder
    radius: 0.004
    height: 0.004
    position: [0, 0, 0.04]
    color: dark_green
    material: matte
colors: {peel: orange}
instances:
  - {}
  - scale: [0.75, 0.75, 0.65]
  - colors: {peel: yellow}
    scale: [1.15, 1.15, 1.05]
