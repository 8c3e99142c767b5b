id: banana
description: a curved banana
parts:
  fruit:
    shape: sweep
    bend_radius: 0.12
    arc: 80
    radii: [0.006, 0.015, 0.018, 0.018, 0.016, 0.008, 0.005]
    rotation: [0, 90, 0]
    color: peel
    material: fruit
    texture:
      - {pattern: gradient, v0: 0.85, v1: 1.0, color: brown}
      - {pattern: spots, count: 30, size: 0.12, density: 0.3, color: brown}
colors: {peel: yellow}
instances:
  - {}
  - colors: {peel: pale_yellow}
    scale: [1.15, 1.1, 1.1]
  - colors: {peel: lime}
    scale: [0.85, 0.9, 0.9]
    textures: {fruit: [{pattern: gradient, v0: 0.0, v1: 0.2, color: green}]}
