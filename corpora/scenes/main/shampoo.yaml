id: shampoo
description: a shampoo bottle with an oval body and a cap
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.03, 0], [0.033, 0.02], [0.033, 0.15], [0.022, 0.175], [0, 0.175]]
    color: body
    material: plastic
    texture: [{pattern: band, v0: 0.3, v1: 0.6, u0: 0.05, u1: 0.45, color: label, print: true, color2: ink}]
  cap:
    shape: cylinder
    radius: 0.014
    height: 0.028
    position: [0, 0, 0.188]
    color: cap
    material: glossy
colors: {body: blue, label: white, ink: navy, cap: white}
instances:
  - scale: [1, 0.55, 1]
  - colors: {body: pink, label: white, ink: purple, cap: purple}
    scale: [0.9, 0.5, 0.85]
  - colors: {body: white, label: green, ink: dark_green, cap: green}
    scale: [1.05, 0.65, 1.15]
