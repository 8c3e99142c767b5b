id: dice
description: a large foam die
parts:
  cube:
    shape: box
    size: [0.06, 0.06, 0.06]
    color: body
    material: matte
    texture: [{pattern: spots, count: 3, size: 0.25, density: 0.6, color: pip}]
colors: {body: white, pip: black}
instances:
  - {}
  - colors: {body: red, pip: white}
    scale: 0.7
