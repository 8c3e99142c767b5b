id: lemon
description: a lemon lying on its side
parts:
  fruit: {shape: ellipsoid, radii: [0.04, 0.028, 0.028], color: peel, material: fruit, texture: [{pattern: noise, scale: 80, amount: 0.2}]}
  tip: {shape: sphere, radius: 0.006, position: [0.039, 0, 0], color: peel, material: fruit}
colors: {peel: yellow}
instances:
  - {}
  - colors: {peel: lime}
    scale: 0.85
