"""docs/blender.png: the Blender extension's work, rendered headless.

The bundled CMU walk loses its root translation (as a clip captured or keyframed in place),
is imported into Blender, and the extension's operator (*Estimate root* in the sidebar)
puts a root under it; Cycles then renders a pose every 0.6 s along the estimated
hips path (orange) beside the captured one (grey). Needs the ``blender`` extra:

    python docs/blender_picture.py [--out docs/blender.png] [--samples 16]
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile

import numpy as np

POSE_EVERY_S = 0.6


def hips_path(armature, frames) -> np.ndarray:
    import bpy

    path = []
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        path.append(armature.matrix_world @ armature.pose.bones[0].head)
    return np.array(path)


def poses_mesh(armature, frames, name: str):
    """One mesh of the skeleton at each of ``frames``: a thin tube from every joint to its
    parent, and along the last bone of each chain (toes, fingers, head)."""
    import bmesh
    import bpy
    import mathutils

    mesh = bmesh.new()
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        for bone in armature.pose.bones:
            ends = [(bone.parent.head, bone.head)] if bone.parent else []
            ends += [] if bone.children else [(bone.head, bone.tail)]
            for start, end in ends:
                start, end = armature.matrix_world @ start, armature.matrix_world @ end
                length = (end - start).length
                if length < 1e-3:
                    continue
                turn = mathutils.Vector((0, 0, 1)).rotation_difference(end - start).to_matrix().to_4x4()
                place = mathutils.Matrix.Translation((start + end) / 2) @ turn
                bmesh.ops.create_cone(mesh, cap_ends=True, segments=8, radius1=0.02, radius2=0.02, depth=length, matrix=place)
    data = bpy.data.meshes.new(name)
    mesh.to_mesh(data)
    return bpy.data.objects.new(name, data)


def tube(points: np.ndarray, name: str, radius: float):
    import bpy

    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions, curve.bevel_depth = "3D", radius
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    spline.points.foreach_set("co", np.hstack([points, np.ones((len(points), 1))]).ravel().astype(np.float32))
    return bpy.data.objects.new(name, curve)


def material(name: str, colour: tuple[float, float, float]):
    import bpy

    made = bpy.data.materials.new(name)
    made.diffuse_color = (*colour, 1.0)
    made.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*colour, 1.0)
    return made


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(pathlib.Path(__file__).with_name("blender.png")))
    parser.add_argument("--samples", type=int, default=16)
    args = parser.parse_args()

    import bpy
    import mathutils

    import rootmotion
    from rootmotion.blender_addon import extension
    from rootmotion.demo import demo_clip

    captured = demo_clip()
    in_place = captured.replace(root_positions=np.broadcast_to(captured.root_positions[:1], captured.root_positions.shape).copy())
    folder = pathlib.Path(tempfile.mkdtemp(prefix="rootmotion-picture-"))
    rootmotion.save(captured, folder / "captured.bvh")
    rootmotion.save(in_place, folder / "in-place.bvh")

    bpy.ops.wm.read_homefile(use_empty=True)
    extension.register()
    scene = bpy.context.scene
    bpy.ops.import_anim.bvh(filepath=str(folder / "captured.bvh"), update_scene_fps=True, global_scale=0.01)
    truth = bpy.context.active_object
    bpy.ops.import_anim.bvh(filepath=str(folder / "in-place.bvh"), update_scene_fps=True, global_scale=0.01)
    armature = bpy.context.active_object
    bpy.context.view_layer.objects.active = armature
    assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}  # the sidebar's button

    first, last = (int(v) for v in armature.animation_data.action.frame_range)
    every = max(int(round(POSE_EVERY_S * scene.render.fps / scene.render.fps_base)), 1)
    frames = list(range(first, last + 1))
    estimated_path, captured_path = hips_path(armature, frames), hips_path(truth, frames)
    poses = poses_mesh(armature, frames[::every], "poses")
    orange, grey = material("estimate", (0.9, 0.35, 0.05)), material("captured", (0.25, 0.25, 0.25))
    poses.data.materials.append(orange)
    shown = [poses, tube(estimated_path, "estimated hips", 0.012), tube(captured_path, "captured hips", 0.008)]
    shown[1].data.materials.append(orange)
    shown[2].data.materials.append(grey)
    for thing in shown:
        scene.collection.objects.link(thing)
    for thing in (truth, armature):
        thing.hide_render = True

    centre = (estimated_path.min(axis=0) + estimated_path.max(axis=0)) / 2
    centre[2] = 0.85  # about the middle of the body
    travel = estimated_path[-1, :2] - estimated_path[0, :2]
    extent = max(float(np.linalg.norm(travel)), 1.0)
    side = np.array([travel[1], -travel[0], 0.0]) / extent  # the camera looks at the walk from its side
    bpy.ops.mesh.primitive_plane_add(size=extent * 6, location=(centre[0], centre[1], 0))
    bpy.context.active_object.data.materials.append(material("floor", (0.8, 0.8, 0.78)))
    bpy.ops.object.light_add(type="SUN", rotation=(0.5, 0.3, 0.9))
    bpy.context.active_object.data.energy = 3.0
    bpy.ops.object.camera_add(location=tuple(centre + side * extent * 1.25 + [0.0, 0.0, extent * 0.35]))
    camera = bpy.context.active_object
    camera.rotation_euler = (camera.location - mathutils.Vector(centre)).to_track_quat("Z", "Y").to_euler()
    camera.data.lens = 30
    scene.camera = camera
    scene.world = bpy.data.worlds.new("sky")
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.9, 0.92, 0.95, 1.0)
    scene.render.engine = "CYCLES"
    scene.cycles.samples, scene.cycles.use_denoising = args.samples, True
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1000, 400, 100
    scene.render.image_settings.compression = 100
    scene.render.filepath = str(pathlib.Path(args.out).resolve())
    bpy.ops.render.render(write_still=True)
    gap = np.linalg.norm((captured_path[-1] - captured_path[0] - estimated_path[-1] + estimated_path[0])[:2]) * 100
    print(f"wrote {args.out}: the estimated path ends {gap:.0f} cm from the captured one")


if __name__ == "__main__":
    main()
