id: donut
description: a ring doughnut with icing
parts:
  ring:
    shape: torus
    radius: 0.03
    tube: 0.016
    rotation: [90, 0, 0]
    color: dough
    material: matte
    texture: [{pattern: gradient, v0: 0.0, v1: 0.01, color: icing}, {pattern: spots, count: 40, size: 0.2, density: 0.4, color: sprinkle}]
colors: {dough: tan, icing: pink, sprinkle: blue}
instances:
  - {}
  - colors: {dough: tan, icing: brown, sprinkle: white}
    scale: [1.1, 1.1, 0.9]
