# Surface materials: Blinn-Phong terms and how the depth sensor copes (vision/synthetic/catalog.py Material).
materials:
  matte: {specular: 0.02, shininess: 4}
  paper: {specular: 0.04, shininess: 6}
  cardboard: {specular: 0.03, shininess: 5}
  fabric: {specular: 0.0, shininess: 1}
  sponge: {specular: 0.0, shininess: 1, ir_dropout: 0.02}
  plastic: {specular: 0.25, shininess: 32, glare_dropout: 0.3}
  glossy: {specular: 0.5, shininess: 64, glare_dropout: 0.7}
  ceramic: {specular: 0.45, shininess: 48, glare_dropout: 0.6}
  metal: {specular: 0.8, shininess: 96, ir_dropout: 0.05, glare_dropout: 0.9}
  glass: {specular: 0.9, shininess: 128, ir_dropout: 0.45, glare_dropout: 1.0}
  fruit: {specular: 0.18, shininess: 20, glare_dropout: 0.2}
  wood: {specular: 0.12, shininess: 16}
  varnished_wood: {specular: 0.3, shininess: 40, glare_dropout: 0.4}
  laminate: {specular: 0.2, shininess: 24, glare_dropout: 0.3}
