id: mug
description: a drinking mug with a handle
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.04, 0], [0.041, 0.095], [0.036, 0.095], [0.035, 0.008], [0, 0.008]]
    color: body
    material: ceramic
  handle:
    shape: torus
    radius: 0.027
    tube: 0.0065
    arc: 220
    position: [0.038, 0, 0.05]
    color: body
    material: ceramic
colors: {body: white}
instances:
  - colors: {body: red}
  - colors: {body: white}
    scale: [1.1, 1.1, 0.9]
    textures: {body: [{pattern: stripes, axis: v, count: 5, width: 0.3, color: blue}]}
  - colors: {body: dark_green}
    scale: [0.9, 0.9, 1.15]
    textures: {body: [{pattern: band, v0: 0.35, v1: 0.5, u0: 0.1, u1: 0.4, color: yellow}]}
