# A small room made of YAML primitives and mesh files (schema: docs/worlds.md).
#   wallflow sim --world data/worlds/example_room.yaml
name: example_room
start: {position: [9.0, 1.0, 1.0], yaw_deg: 180}   # 1 m from the south wall, wall on the left
meshes:
  # Four 3 m walls of a 12 m x 8 m room, anticlockwise; procedural texture by default.
  - name: south
    wall: {from: [0, 0], to: [12, 0], height: 3}
  - name: east
    wall: {from: [12, 0], to: [12, 8], height: 3, textureless_sections: [[2.0, 5.0]]}
  - name: north
    wall: {from: [12, 8], to: [0, 8], height: 3}
    material: {procedural: {feature_size_m: 0.25, seed: 7}}
  - name: west
    wall: {from: [0, 8], to: [0, 0], height: 3}
    material: {textureless: true, albedo: [0.6, 0.6, 0.55]}
  # Keenan Crane's Spot (Y-up OBJ without MTL): the texture is bound here.
  - name: spot
    file: ../meshes/spot/spot_triangulated.obj
    up_axis: y
    transform: {translation: [6, 4, 1.105], rotation_deg: [0, 0, 30], scale: 1.5}
    material: {texture: ../meshes/spot/spot_texture.png}
  # The Khronos BoxTextured cube (GLB, embedded texture), a 1 m crate on the floor.
  - name: crate
    file: ../meshes/BoxTextured-glTF-Binary/BoxTextured.glb
    transform: {translation: [3, 5, 0.5]}
  # A plain box pillar.
  - name: pillar
    box: {size: [0.6, 0.6, 3]}
    transform: {translation: [9, 5.5, 1.5], rotation_deg: [0, 0, 45]}
