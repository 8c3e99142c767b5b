id: tomato
description: a tomato with a green calyx
parts:
  fruit: {shape: ellipsoid, radii: [0.035, 0.035, 0.028], color: skin, material: glossy}
  calyx: {shape: cylinder, radius: 0.01, height: 0.004, position: [0, 0, 0.028], color: green, material: matte}
colors: {skin: red}
instances:
  - {}
  - colors: {skin: orange}
    scale: 0.6
