id: sponge
description: a kitchen sponge with a scouring layer
parts:
  foam:
    shape: box
    size: [0.09, 0.06, 0.025]
    color: foam
    material: sponge
    texture: [{pattern: noise, scale: 140, amount: 0.35, seed: 21}]
  scourer:
    shape: box
    size: [0.09, 0.06, 0.007]
    position: [0, 0, 0.016]
    color: scourer
    material: sponge
    texture: [{pattern: noise, scale: 200, amount: 0.3, seed: 22}]
colors: {foam: yellow, scourer: green}
instances:
  - {}
  - colors: {foam: pink, scourer: dark_grey}
    scale: [1.1, 1.15, 1.2]
  - colors: {foam: pale_yellow, scourer: white}
    scale: [0.8, 0.9, 0.9]
    parts: {scourer: {omit: true}}
