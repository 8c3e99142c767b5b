id: cooking_pot
description: a cooking pot with two side handles
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.09, 0], [0.092, 0.004], [0.092, 0.11], [0.088, 0.11], [0.088, 0.006], [0, 0.006]]
    color: body
    material: metal
  handle_left:
    shape: box
    size: [0.035, 0.05, 0.01]
    position: [-0.105, 0, 0.1]
    color: handle
    material: plastic
  handle_right:
    shape: box
    size: [0.035, 0.05, 0.01]
    position: [0.105, 0, 0.1]
    color: handle
    material: plastic
colors: {body: silver, handle: black}
instances:
  - {}
  - colors: {body: red, handle: black}
    scale: [0.75, 0.75, 0.8]
    parts: {body: {material: ceramic}}
  - colors: {body: dark_grey, handle: wood}
    scale: [1.2, 1.2, 1.25]
