id: jar
description: a glass jar with a screw lid
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.038, 0], [0.041, 0.01], [0.041, 0.085], [0.033, 0.097], [0, 0.097]]
    color: contents
    material: glossy
    texture: [{pattern: band, v0: 0.35, v1: 0.7, u0: 0.0, u1: 0.5, color: label, print: true, color2: ink}]
  lid:
    shape: cylinder
    radius: 0.036
    height: 0.016
    position: [0, 0, 0.103]
    color: lid
    material: metal
colors: {contents: red, label: white, ink: red, lid: gold}
instances:
  - {}
  - colors: {contents: cream, label: brown, ink: white, lid: black}
    scale: [1.2, 1.2, 1.3]
  - colors: {contents: orange, label: white, ink: green, lid: white}
    scale: [0.8, 0.8, 0.75]
