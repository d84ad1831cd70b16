"""Cycles timing of the corner_room panorama, for docs/performance.md ("Rendering vs Cycles").

Run by bench/cycles/run.sh:  blender -b --factory-startup -P render_cycles.py -- DIR FRAMES BOUNCES
DIR holds corner_room.obj/.mtl, tile_<m>.png and pose.txt written by
`render_bench --export_obj=DIR`. Renders FRAMES frames of a camera moving 0.1 m per
frame along its heading: Cycles on the CPU, equirectangular panorama 512x256, 1
sample per pixel, no denoising, combined + depth (Z) + vector (motion) passes,
motion blur off, max bounces BOUNCES. Prints one line per frame: wall seconds of
bpy.ops.render.render (frame 1 includes scene export / BVH build), then the median
of frames 2..FRAMES.
"""
import math
import os
import statistics
import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
data_dir = argv[0]
frames = int(argv[1]) if len(argv) > 1 else 10
bounces = int(argv[2]) if len(argv) > 2 else 0

# Empty scene.
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene

# Geometry: the OBJ is in wallflow's world frame (z up), so no axis conversion.
obj_path = os.path.join(data_dir, "corner_room.obj")
if hasattr(bpy.ops.wm, "obj_import"):
    bpy.ops.wm.obj_import(filepath=obj_path, forward_axis="Y", up_axis="Z")
else:
    bpy.ops.import_scene.obj(filepath=obj_path, axis_forward="Y", axis_up="Z")

# Camera at the start pose, level, looking along the heading.
x, y, z, yaw = (float(v) for v in open(os.path.join(data_dir, "pose.txt")).read().split())
cam_data = bpy.data.cameras.new("pano")
cam_data.type = "PANO"
if hasattr(cam_data, "cycles") and hasattr(cam_data.cycles, "panorama_type"):
    cam_data.cycles.panorama_type = "EQUIRECTANGULAR"  # Blender < 4
else:
    cam_data.panorama_type = "EQUIRECTANGULAR"
cam = bpy.data.objects.new("pano", cam_data)
scene.collection.objects.link(cam)
scene.camera = cam
cam.rotation_euler = (math.pi / 2, 0.0, yaw - math.pi / 2)
for f in range(1, frames + 2):
    step = 0.1 * (f - 1)
    cam.location = (x + step * math.cos(yaw), y + step * math.sin(yaw), z)
    cam.keyframe_insert("location", frame=f)

# Light: a sun and a grey sky (wallflow shades ambient + Lambert from a direction).
sun_data = bpy.data.lights.new("sun", type="SUN")
sun = bpy.data.objects.new("sun", sun_data)
scene.collection.objects.link(sun)
sun.rotation_euler = (0.6, 0.3, 0.0)
world = bpy.data.worlds.new("sky")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs[0].default_value = (0.5, 0.5, 0.5, 1.0)
scene.world = world

r = scene.render
r.engine = "CYCLES"
r.resolution_x, r.resolution_y, r.resolution_percentage = 512, 256, 100
r.use_motion_blur = False
r.use_persistent_data = True  # keep the BVH between frames: the steady-state cost
cy = scene.cycles
cy.device = "CPU"
cy.samples = 1
cy.use_adaptive_sampling = False
cy.use_denoising = False
cy.max_bounces = bounces
cy.diffuse_bounces = bounces
cy.glossy_bounces = bounces
cy.transmission_bounces = bounces
cy.transparent_max_bounces = bounces
vl = scene.view_layers[0]
vl.use_pass_combined = True
vl.use_pass_z = True
vl.use_pass_vector = True

times, cpu = [], []
for f in range(1, frames + 1):
    scene.frame_set(f)
    t0, c0 = time.perf_counter(), time.process_time()  # process_time: CPU of all threads
    bpy.ops.render.render(write_still=False)
    times.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
    print(f"CYCLES frame {f} wall {times[-1] * 1e3:.1f} ms cpu {cpu[-1] * 1e3:.1f} ms", flush=True)

save = os.environ.get("CYCLES_SAVE")  # optional PNG of the last frame, to check the scene
if save:
    r.filepath = save
    r.image_settings.file_format = "PNG"
    bpy.ops.render.render(write_still=True)


def steady(v):
    return statistics.median(v[1:]) if len(v) > 1 else v[0]


print(f"CYCLES threads {r.threads} bounces {bounces} first: wall {times[0] * 1e3:.1f} ms "
      f"cpu {cpu[0] * 1e3:.1f} ms; median of frames 2..{frames}: wall {steady(times) * 1e3:.1f} ms "
      f"cpu {steady(cpu) * 1e3:.1f} ms", flush=True)
