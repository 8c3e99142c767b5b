id: bowl
description: an open bowl
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.035, 0], [0.06, 0.03], [0.075, 0.058], [0.071, 0.058], [0.056, 0.031], [0.032, 0.006], [0, 0.006]]
    color: body
    material: ceramic
colors: {body: white}
instances:
  - colors: {body: white}
    textures: {body: [{pattern: stripes, axis: v, count: 1, width: 0.08, phase: -0.45, color: blue}]}
  - colors: {body: blue}
    scale: [0.8, 0.8, 0.9]
  - colors: {body: green}
    scale: [1.2, 1.2, 1.3]
    parts: {body: {material: plastic}}
