id: book
description: a closed book lying flat
parts:
  cover:
    shape: box
    size: [0.15, 0.22, 0.03]
    color: cover
    material: paper
    texture: [{pattern: band, v0: 0.6, v1: 0.85, u0: 0.15, u1: 0.85, color: label, print: true, color2: ink, rows: 2, chars: 12}]
  pages:
    shape: box
    size: [0.142, 0.214, 0.026]
    position: [0.005, 0, 0.0]
    color: off_white
    material: paper
    texture: [{pattern: stripes, axis: v, count: 40, width: 0.5, color: cream}]
colors: {cover: red, label: white, ink: black}
instances:
  - {}
  - colors: {cover: navy, label: gold, ink: navy}
    scale: [1.2, 1.15, 1.4]
  - colors: {cover: green, label: yellow, ink: dark_green}
    scale: [0.85, 0.8, 0.7]
