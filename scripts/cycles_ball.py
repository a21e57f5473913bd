"""Renders render_bench's glass ball in Blender Cycles, for the comparison in docs/rendering.md.

    blender -b --factory-startup --python scripts/cycles_ball.py -- \
        --out OUT.exr --samples N [--light-radius R] [--mnee] [--seed S] [--width W --height H]

The scene is render_bench's `ball_world`: a glass ball (IOR 1.5, radius 1, centre 2.2 above the
floor), a 10 x 10 diffuse floor (albedo 0.8), a light at (0.3, 0.2, 5) of intensity 50 W/sr (a
Cycles point light of power P has intensity P / (4 pi): P = 200 pi), of radius 0.1 (a sphere
light) or 0 (a point light), and the same camera (eye (0, -5, 1.5), looking at (0, 0, 0.4),
vertical field of view 45 degrees). As in speclink (diffuse_bounces 0), light counts only at the
first diffuse vertex of a camera path: Cycles needs one diffuse bounce to path-trace a caustic,
and a floor hit after it is black (Light Path: Diffuse Depth), so floor -> ball -> floor light is
left out of both. Box pixel filter of one pixel, no clamping, no glossy filter, no denoising, no
adaptive sampling.
--mnee: Cycles' manifold next-event estimation ("shadow caustics") on the light, the ball (caster)
and the floor (receiver). Prints the render time in seconds on its last line ("seconds: T").
"""
import argparse
import math
import sys
import time

import bpy


def parse():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser()
    p.add_argument("--out", required=True)
    p.add_argument("--samples", type=int, default=16)
    p.add_argument("--light-radius", type=float, default=0.1)
    p.add_argument("--mnee", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--width", type=int, default=160)
    p.add_argument("--height", type=int, default=120)
    p.add_argument("--threads", type=int, default=2)
    return p.parse_args(argv)


def main():
    a = parse()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    cy = scene.cycles
    cy.device = "CPU"
    cy.samples = a.samples
    cy.use_adaptive_sampling = False
    cy.use_denoising = False
    cy.seed = a.seed
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.max_bounces = 16
    cy.diffuse_bounces = 1
    cy.glossy_bounces = 8
    cy.transmission_bounces = 8
    cy.transparent_max_bounces = 8
    cy.caustics_reflective = True
    cy.caustics_refractive = True
    cy.blur_glossy = 0.0  # "Filter Glossy" (default 1) blurs the caustic paths after a diffuse bounce
    cy.pixel_filter_type = "BOX"
    cy.filter_width = 1.0
    scene.render.threads_mode = "FIXED"
    scene.render.threads = a.threads
    scene.render.resolution_x = a.width
    scene.render.resolution_y = a.height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "ZIP"
    scene.view_settings.view_transform = "Standard"
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world

    # The floor: diffuse 0.8, black after a diffuse bounce.
    floor_mat = bpy.data.materials.new("floor")
    floor_mat.use_nodes = True
    nt = floor_mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.8, 0.8, 0.8, 1.0)
    black = nt.nodes.new("ShaderNodeBsdfDiffuse")
    black.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    path = nt.nodes.new("ShaderNodeLightPath")
    greater = nt.nodes.new("ShaderNodeMath")
    greater.operation = "GREATER_THAN"
    greater.inputs[1].default_value = 0.5
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(path.outputs["Diffuse Depth"], greater.inputs[0])
    nt.links.new(greater.outputs[0], mix.inputs["Fac"])
    nt.links.new(diffuse.outputs[0], mix.inputs[1])
    nt.links.new(black.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    bpy.ops.mesh.primitive_plane_add(size=10.0, location=(0.0, 0.0, 0.0))
    floor = bpy.context.active_object
    floor.data.materials.append(floor_mat)

    glass_mat = bpy.data.materials.new("glass")
    glass_mat.use_nodes = True
    gt = glass_mat.node_tree
    gt.nodes.clear()
    gout = gt.nodes.new("ShaderNodeOutputMaterial")
    glass = gt.nodes.new("ShaderNodeBsdfGlass")
    glass.distribution = "SHARP"
    glass.inputs["IOR"].default_value = 1.5
    glass.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    gt.links.new(glass.outputs[0], gout.inputs["Surface"])
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, location=(0.0, 0.0, 2.2), segments=256,
                                         ring_count=128)
    ball = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    ball.data.materials.append(glass_mat)

    light_data = bpy.data.lights.new("key", type="POINT")
    light_data.energy = 4.0 * math.pi * 50.0  # intensity P / (4 pi) = 50 W/sr
    light_data.shadow_soft_size = a.light_radius
    light = bpy.data.objects.new("key", light_data)
    light.location = (0.3, 0.2, 5.0)
    scene.collection.objects.link(light)

    if a.mnee:
        light_data.cycles.is_caustics_light = True
        ball.cycles.is_caustics_caster = True
        floor.cycles.is_caustics_receiver = True

    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = math.radians(45.0)
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = (0.0, -5.0, 1.5)
    direction = (0.0 - 0.0, 0.0 + 5.0, 0.4 - 1.5)
    import mathutils  # noqa: E402 (Blender's)

    cam.rotation_euler = mathutils.Vector(direction).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam

    scene.render.filepath = a.out
    start = time.time()
    bpy.ops.render.render(write_still=True)
    print("seconds: %.3f" % (time.time() - start))


main()
