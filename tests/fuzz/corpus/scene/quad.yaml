is_3d: true
meshes:
  - quad: {size: [40, 30]}
    material: {textureless: true}
  - builtin: corner_room
