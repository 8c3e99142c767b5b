id: cucumber
description: a cucumber lying on the table
parts:
  body: {shape: capsule, radius: 0.02, length: 0.16, rotation: [0, 90, 0], color: skin, material: fruit, texture: [{pattern: spots, count: 20, size: 0.15, density: 0.5, color: lime}]}
colors: {skin: dark_green}
instances:
  - {}
  - colors: {skin: green}
    scale: [0.8, 1.2, 1.2]
