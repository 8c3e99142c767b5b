id: frying_pan
description: a frying pan with a long handle
parts:
  pan:
    shape: lathe
    profile: [[0, 0], [0.1, 0], [0.12, 0.045], [0.115, 0.045], [0.097, 0.005], [0, 0.005]]
    color: coating
    material: metal
  handle: {shape: box, size: [0.16, 0.03, 0.015], position: [0.19, 0, 0.04], rotation: [0, -10, 0], color: black, material: plastic}
colors: {coating: dark_grey}
instances:
  - {}
  - colors: {coating: red}
    scale: [0.8, 0.8, 1.0]
