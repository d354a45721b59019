"""Builds a small furnished room in Blender and exports it with Blender's own glTF exporter, as
a user of radray would: `blender -b --factory-startup --python scenes/blender/make_room.py -- OUT.glb`.

The room (4 x 4 x 2.7 m, Blender's z up) has a window with a glass pane in its north wall, a
sun lamp shining through it, a point lamp of 60 W, a spot of 120 W, a small emissive panel
(strength 4), a wall mirror, a solid glass ball and a textured floor. Lamps are exported in the
exporter's default "Standard" lighting mode (683 lm per W; see radray_scene::LightUnits and the
README): read the file with `radray render --light-units blender-standard`.

Every number a test checks is set here: the point lamp's 60 W is, in Cycles' and radray's terms,
60 / (4 pi) W/sr; the sun's strength 8 is 8 W/m^2; the panel's strength 4 is radiance 4.
"""
import math
import sys

import bpy
from mathutils import Vector

out = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "blender-room.glb"

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene


def material(name, base=(0.8, 0.8, 0.8), metallic=0.0, roughness=1.0, transmission=0.0, ior=1.5, emission=None, strength=0.0, texture=None, thickness=None):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*base, 1.0)
    p.inputs["Metallic"].default_value = metallic
    p.inputs["Roughness"].default_value = roughness
    p.inputs["Transmission"].default_value = transmission
    p.inputs["IOR"].default_value = ior
    p.inputs["Specular"].default_value = 0.5
    if emission is not None:
        p.inputs["Emission"].default_value = (*emission, 1.0)
        p.inputs["Emission Strength"].default_value = strength
    if texture is not None:
        t = m.node_tree.nodes.new("ShaderNodeTexImage")
        t.image = texture
        m.node_tree.links.new(t.outputs["Color"], p.inputs["Base Color"])
    if thickness is not None:
        # The exporter writes KHR_materials_volume from the "glTF Material Output" group's
        # Thickness: a solid glass object, not a thin pane.
        group = bpy.data.node_groups.get("glTF Material Output") or bpy.data.node_groups.new("glTF Material Output", "ShaderNodeTree")
        if "Thickness" not in group.inputs:
            group.inputs.new("NodeSocketFloat", "Thickness")
        g = m.node_tree.nodes.new("ShaderNodeGroup")
        g.node_tree = group
        g.inputs["Thickness"].default_value = thickness
    return m


def mesh(name, quads, mat, uv_scale=None):
    """A mesh of quads, each four corners counter-clockwise seen from the side that faces the
    room (its front)."""
    verts, faces = [], []
    for q in quads:
        faces.append(tuple(range(len(verts), len(verts) + 4)))
        verts.extend(q)
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    if uv_scale is not None:
        uv = me.uv_layers.new(name="UVMap")
        for loop in me.loops:
            v = me.vertices[loop.vertex_index].co
            uv.data[loop.index].uv = (v.x * uv_scale, v.y * uv_scale)
    me.update()
    ob = bpy.data.objects.new(name, me)
    ob.data.materials.append(mat)
    scene.collection.objects.link(ob)
    return ob


# A checkered floor texture: two tones of wood, 8 x 8 squares.
img = bpy.data.images.new("floor_checker", 64, 64)
px = []
for y in range(64):
    for x in range(64):
        light = ((x // 8) + (y // 8)) % 2 == 0
        px.extend((0.55, 0.38, 0.22, 1.0) if light else (0.35, 0.22, 0.12, 1.0))
img.pixels = px
img.pack()

white = material("white_paint", (0.75, 0.75, 0.72))
floor = material("wood_floor", texture=img)
pane = material("window_glass", (1.0, 1.0, 1.0), roughness=0.0, transmission=1.0, ior=1.5)
glass = material("glass_ball", (1.0, 1.0, 1.0), roughness=0.0, transmission=1.0, ior=1.5, thickness=0.6)
mirror = material("mirror", (0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)
panel = material("light_panel", (0.0, 0.0, 0.0), emission=(1.0, 1.0, 1.0), strength=4.0)
for m in (white, floor, mirror, panel):
    m.use_backface_culling = True

w, h = 2.0, 2.7
mesh("floor", [[(-w, -w, 0), (w, -w, 0), (w, w, 0), (-w, w, 0)]], floor, uv_scale=0.5)
mesh("ceiling", [[(-w, -w, h), (-w, w, h), (w, w, h), (w, -w, h)]], white)
mesh("walls", [
    [(-w, -w, 0), (-w, w, 0), (-w, w, h), (-w, -w, h)],   # west, facing +x
    [(w, -w, 0), (w, -w, h), (w, w, h), (w, w, 0)],       # east, facing -x
    [(-w, -w, 0), (-w, -w, h), (w, -w, h), (w, -w, 0)],   # south, facing +y
], white)
# The north wall (y = w, facing -y) around a window x in [-0.8, 0.8], z in [0.9, 2.1].
xs, zs = (-w, -0.8, 0.8, w), (0.0, 0.9, 2.1, h)
north = []
for i in range(3):
    for j in range(3):
        if (i, j) != (1, 1):
            x0, x1, z0, z1 = xs[i], xs[i + 1], zs[j], zs[j + 1]
            north.append([(x0, w, z0), (x1, w, z0), (x1, w, z1), (x0, w, z1)])
mesh("north_wall", north, white)
mesh("window_pane", [[(-0.8, w, 0.9), (0.8, w, 0.9), (0.8, w, 2.1), (-0.8, w, 2.1)]], pane)
mesh("wall_mirror", [[(-w + 0.01, -0.9, 0.6), (-w + 0.01, 0.5, 0.6), (-w + 0.01, 0.5, 2.0), (-w + 0.01, -0.9, 2.0)]], mirror)
mesh("light_panel", [[(w - 0.01, -0.6, 1.6), (w - 0.01, -0.6, 2.0), (w - 0.01, -0.2, 2.0), (w - 0.01, -0.2, 1.6)]], panel)

bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, location=(0.6, 0.2, 0.3), segments=32, ring_count=16)
ball = bpy.context.active_object
ball.name = "glass_ball"
bpy.ops.object.shade_smooth()
ball.data.materials.append(glass)


def lamp(name, kind, energy, location, towards=None, **extra):
    data = bpy.data.lights.new(name, kind)
    data.energy = energy
    data.color = extra.pop("color", (1.0, 1.0, 1.0))
    for k, v in extra.items():
        setattr(data, k, v)
    ob = bpy.data.objects.new(name, data)
    ob.location = location
    if towards is not None:
        # A lamp shines along its local -Z.
        ob.rotation_euler = Vector(towards).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(ob)
    return ob


lamp("sun", "SUN", 8.0, (0.0, 4.0, 4.0), towards=(0.3, -0.71, -0.64), color=(1.0, 0.93, 0.8), angle=0.0)
lamp("ceiling_bulb", "POINT", 60.0, (0.8, -0.8, 2.4), color=(1.0, 0.8, 0.6), shadow_soft_size=0.0)
lamp("reading_spot", "SPOT", 120.0, (-1.5, -1.5, 2.5), towards=(0.8, 1.4, -2.5), spot_size=math.radians(50.0), spot_blend=0.25, shadow_soft_size=0.0)

cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
cam.location = (-1.7, -1.8, 1.6)
cam.rotation_euler = (Vector((0.3, 0.6, 0.6)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.sensor_fit = "VERTICAL"
cam.data.angle_y = math.radians(60.0)
scene.collection.objects.link(cam)
scene.camera = cam
scene.render.resolution_x, scene.render.resolution_y = 512, 512

bpy.ops.export_scene.gltf(filepath=out, export_format="GLB", export_cameras=True, export_lights=True, export_yup=True, export_apply=True, convert_lighting_mode="SPEC")
print(f"make_room: wrote {out}")
