id: hammer
description: a claw hammer lying flat
parts:
  handle: {shape: box, size: [0.025, 0.25, 0.02], color: grip, material: wood}
  head: {shape: box, size: [0.1, 0.025, 0.025], position: [0.02, 0.13, 0.0], color: silver, material: metal}
colors: {grip: wood}
instances:
  - {}
  - colors: {grip: yellow}
    scale: [1.0, 0.8, 1.0]
    parts: {handle: {material: plastic}}
