id: water_bottle
description: a plastic water bottle with a label and a cap
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.031, 0], [0.033, 0.01], [0.033, 0.16], [0.016, 0.195], [0.014, 0.205], [0, 0.205]]
    color: body
    material: glossy
    texture: [{pattern: band, v0: 0.3, v1: 0.5, color: label, print: true, color2: ink}]
  cap:
    shape: cylinder
    radius: 0.0155
    height: 0.02
    position: [0, 0, 0.214]
    color: cap
    material: plastic
colors: {body: light_blue, label: blue, ink: white, cap: blue}
instances:
  - {}
  - colors: {body: glass_tint, label: white, ink: green, cap: white}
    scale: [1.15, 1.15, 1.2]
  - colors: {body: silver, label: black, ink: orange, cap: black}
    scale: [0.95, 0.95, 0.9]
    parts: {body: {material: metal}}
