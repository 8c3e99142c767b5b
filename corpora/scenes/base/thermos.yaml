id: thermos
description: a vacuum flask with a cup lid
parts:
  body: {shape: cylinder, radius: 0.035, height: 0.22, color: body, material: metal}
  lid: {shape: cylinder, radius: 0.037, height: 0.06, position: [0, 0, 0.14], color: lid, material: plastic}
colors: {body: silver, lid: black}
instances:
  - {}
  - colors: {body: green, lid: dark_grey}
    scale: [1.2, 1.2, 0.8]
