start: {position: [0, 1, 1], yaw_deg: 0}
meshes:
  - wall: {from: [0, 0], to: [10, 0], height: 2, textureless_sections: [[2, 5]]}
    material: {albedo: [0.5, 0.5, 0.5], procedural: {feature_size_m: 0.3, seed: 7}}
