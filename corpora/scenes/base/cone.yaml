id: cone
description: a generic cone shape
parts:
  shape: {shape: cone, radius: 0.06, height: 0.08, color: body, material: matte}
colors: {body: yellow}
instances:
  - {}
  - colors: {body: purple}
    scale: [1.0, 1.0, 1.6]
