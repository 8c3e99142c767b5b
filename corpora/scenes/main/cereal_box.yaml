id: cereal_box
description: a tall cereal box
parts:
  box:
    shape: box
    size: [0.19, 0.07, 0.28]
    color: body
    material: cardboard
    texture:
      - {pattern: band, v0: 0.65, v1: 0.9, u0: 0.1, u1: 0.9, color: label, print: true, color2: ink}
      - {pattern: spots, count: 6, size: 0.35, density: 0.35, color: accent, seed: 12}
colors: {body: yellow, label: red, ink: white, accent: orange}
instances:
  - {}
  - colors: {body: green, label: white, ink: dark_green, accent: yellow}
    scale: [1.1, 1.1, 0.85]
