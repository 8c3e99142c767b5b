id: flashlight
description: a torch lying on its side
parts:
  body: {shape: cylinder, radius: 0.016, height: 0.15, rotation: [0, 90, 0], color: body, material: metal}
  head: {shape: cone, radius: 0.018, top_radius: 0.026, height: 0.04, position: [0.095, 0, 0], rotation: [0, 90, 0], color: body, material: metal}
colors: {body: black}
instances:
  - {}
  - colors: {body: blue}
    scale: [0.8, 1.1, 1.1]
