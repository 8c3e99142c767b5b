id: screwdriver
description: a screwdriver lying on the table
parts:
  grip: {shape: capsule, radius: 0.013, length: 0.08, rotation: [90, 0, 0], color: grip, material: plastic}
  shaft: {shape: cylinder, radius: 0.003, height: 0.1, position: [0, 0.09, 0], rotation: [90, 0, 0], color: silver, material: metal}
colors: {grip: red}
instances:
  - {}
  - colors: {grip: yellow}
    textures: {grip: [{pattern: stripes, axis: v, count: 4, width: 0.3, color: black}]}
