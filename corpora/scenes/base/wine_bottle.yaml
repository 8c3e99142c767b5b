id: wine_bottle
description: a wine bottle
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.037, 0], [0.037, 0.2], [0.03, 0.24], [0.013, 0.26], [0.013, 0.3], [0, 0.3]]
    color: body
    material: glossy
    texture: [{pattern: band, v0: 0.3, v1: 0.5, color: label, print: true, color2: ink}]
colors: {body: dark_green, label: cream, ink: dark_red}
instances:
  - {}
  - colors: {body: dark_red, label: white, ink: black}
    scale: [1.1, 1.1, 0.9]
