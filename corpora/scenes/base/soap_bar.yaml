id: soap_bar
description: a bar of soap
parts:
  bar: {shape: ellipsoid, radii: [0.045, 0.03, 0.015], color: soap, material: plastic}
colors: {soap: pink}
instances:
  - {}
  - colors: {soap: white}
    scale: [1.1, 1.0, 1.3]
  - colors: {soap: light_blue}
    scale: [0.8, 0.9, 1.0]
