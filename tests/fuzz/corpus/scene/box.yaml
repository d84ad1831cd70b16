meshes:
  - box: {size: [1, 2, 3]}
    transform: {translation: [1, 0, 1], rotation_deg: [0, 0, 45], scale: 2}
