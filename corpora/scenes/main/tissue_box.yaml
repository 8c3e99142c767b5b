id: tissue_box
description: a box of tissues with a tissue sticking out
parts:
  box:
    shape: box
    size: [0.23, 0.12, 0.085]
    color: body
    material: cardboard
    texture: [{pattern: stripes, axis: u, count: 9, width: 0.3, color: stripe}]
  tissue:
    shape: ellipsoid
    radii: [0.04, 0.02, 0.03]
    position: [0, 0, 0.045]
    color: white
    material: paper
colors: {body: light_blue, stripe: white}
instances:
  - {}
  - colors: {body: purple, stripe: pink}
    scale: [0.55, 1.0, 1.45]
