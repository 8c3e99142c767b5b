id: cup
description: a tapered drinking cup without a handle
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.027, 0], [0.039, 0.1], [0.036, 0.1], [0.025, 0.005], [0, 0.005]]
    color: body
    material: paper
    texture: [{pattern: stripes, axis: u, count: 12, width: 0.5, color: stripe}]
colors: {body: white, stripe: red}
instances:
  - {}
  - colors: {body: light_grey, stripe: orange}
    scale: [1.1, 1.1, 0.8]
    parts: {body: {material: plastic}}
