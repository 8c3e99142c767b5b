id: box_of_cookies
description: a cardboard box of cookies
parts:
  box:
    shape: box
    size: [0.2, 0.06, 0.13]
    color: body
    material: cardboard
    texture:
      - {pattern: band, v0: 0.55, v1: 0.85, u0: 0.1, u1: 0.9, color: label, print: true, color2: ink}
      - {pattern: spots, count: 8, size: 0.3, density: 0.4, color: cookie, seed: 6}
colors: {body: blue, label: yellow, ink: red, cookie: tan}
instances:
  - {}
  - colors: {body: red, label: white, ink: brown, cookie: brown}
    scale: [1.2, 1.3, 0.8]
  - colors: {body: yellow, label: brown, ink: white, cookie: brown}
    scale: [0.8, 1.0, 1.3]
