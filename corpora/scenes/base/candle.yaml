id: candle
description: a pillar candle with a wick
parts:
  wax: {shape: cylinder, radius: 0.03, height: 0.1, color: wax, material: matte}
  wick: {shape: cylinder, radius: 0.0015, height: 0.012, position: [0, 0, 0.055], color: black, material: matte}
colors: {wax: cream}
instances:
  - {}
  - colors: {wax: red}
    scale: [0.7, 0.7, 1.8]
