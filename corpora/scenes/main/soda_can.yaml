id: soda_can
description: a drinks can
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.027, 0], [0.033, 0.01], [0.033, 0.108], [0.027, 0.12], [0, 0.12]]
    color: body
    material: metal
    texture: [{pattern: band, v0: 0.32, v1: 0.62, color: label, print: true, color2: ink, chars: 10, rows: 1}]
colors: {body: red, label: white, ink: red}
instances:
  - {}
  - colors: {body: silver, label: blue, ink: silver}
  - colors: {body: green, label: lime, ink: dark_green}
    scale: [0.85, 0.85, 1.25]
