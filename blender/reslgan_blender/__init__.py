"""reslgan for Blender: stylize the active armature's action from a panel (3D view > Sidebar > reslgan).

The operator ``bpy.ops.reslgan.stylize(style="old", strength=1.0, pace="keep", posture="drop", fix_feet=True,
model="", joint_map="")`` (and ``split``, ``posture_strength``, ``dynamics_strength``, ``parts``, ``mix``: the CLI's
``--posture-strength``, ``--dynamics-strength``, ``--parts`` and ``--mix``) reads the armature's current action as a
motion (``action.read_action``), stylizes it with the package's Python API (``reslgan.stylize_motion``: the rig
mapped, stylized and written back on itself exactly as ``reslgan stylize`` does for a BVH file) and adds the result
as a new action ``<action>_<style>``, assigned to the armature; the original action is kept unchanged (and given a
fake user, so it is not lost when the file is saved).

The add-on zip (``make blender-addon``) carries the inference part of reslgan and the bundled model in ``lib/``, and
PyYAML (pure Python, MIT licence), so it needs nothing Blender's Python lacks (numpy is Blender's).
"""

from __future__ import annotations

import os
import sys

_LIB = os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib")
if os.path.isdir(_LIB) and _LIB not in sys.path:
    sys.path.insert(0, _LIB)  # the reslgan and PyYAML this zip carries, before any other

import bpy  # noqa: E402
from bpy.props import BoolProperty, EnumProperty, FloatProperty, PointerProperty, StringProperty  # noqa: E402

from . import action as action_io  # noqa: E402

bl_info = {
    "name": "reslgan: motion style transfer",
    "author": "reslgan",
    "version": (0, 3, 0),
    "blender": (4, 2, 0),
    "location": "View3D > Sidebar > reslgan",
    "description": "Stylize the active armature's action (old, tired, feminine, ...) into a new action, "
    "keeping its path, velocities and foot contacts",
    "category": "Animation",
}

PACES = [("keep", "Input", "Keep the input's timing and velocities"),
         ("style", "Style", "Play the clip at the style's own walking pace")]  # fmt: skip
POSTURES = [("drop", "Drop", "Replace the performer's own way of standing with the style's"),
            ("keep", "Keep", "Keep the performer's own posture under the style")]  # fmt: skip

_MODELS: dict[str, object] = {}  # model file ('' = the bundled one) -> loaded model: loaded once per session


def load_model(path: str):
    """The model of ``path`` ('' or None: the model bundled with reslgan), loaded once."""
    key = bpy.path.abspath(path) if path else ""
    if key not in _MODELS:
        import reslgan

        _MODELS[key] = reslgan.load_model(key or None)
    return _MODELS[key]


def _style_items(settings, context):
    try:
        styles = load_model(settings.model).styles
    except (ValueError, OSError) as exc:
        return [("", "(no model)", str(exc))]
    _style_items.cache = [(s, s, f"stylize into {s}") for s in styles]  # Blender needs the list kept alive
    return _style_items.cache


def _choices() -> dict:
    """The stylize choices, as Blender properties: the panel's settings and the operator's arguments alike."""
    return {
        "strength": FloatProperty(name="Strength", default=1.0, min=0.0, max=2.0,
                                  description="How much of the style's change: 0 the input, 1 the model, up to 2"),
        "split": BoolProperty(name="Posture and dynamics apart", default=False,
                              description="Give the style's posture (its mean over the clip) and its dynamics (the "
                              "rest) their own strengths"),
        "posture_strength": FloatProperty(name="Posture", default=1.0, min=0.0, max=2.0,
                                          description="How much of the style's posture: a stoop, a lean"),
        "dynamics_strength": FloatProperty(name="Dynamics", default=1.0, min=0.0, max=2.0,
                                           description="How much of the rest of the change: a sway, a swing"),
        "parts": StringProperty(name="Parts", default="",
                                description="The style on some body regions only: upper, lower, spine, arms, legs, "
                                "or weights such as legs=0,arms=1; empty: the whole body"),
        "mix": StringProperty(name="Mix", default="",
                              description="A blend of styles instead of the style, e.g. old:0.5,tired:0.5"),
        "pace": EnumProperty(name="Pace", items=PACES, default="keep"),
        "posture": EnumProperty(name="Posture", items=POSTURES, default="drop"),
        "fix_feet": BoolProperty(name="Fix feet", default=True,
                                 description="Lock the feet during the input's contacts, on its floor"),
        "model": StringProperty(name="Model", subtype="FILE_PATH", default="",
                                description="A model file (.npz); empty: the model bundled with reslgan"),
        "joint_map": StringProperty(name="Joint map", subtype="FILE_PATH", default="",
                                    description="A joint-map YAML for a rig reslgan does not know; empty: detect it"),
    }  # fmt: skip


class ReslganSettings(bpy.types.PropertyGroup):
    """The panel's choices, kept with the scene."""

    __annotations__ = {"style": EnumProperty(name="Style", items=_style_items, description="The style to stylize into"),
                       **_choices()}  # fmt: skip


def stylize_armature(context, obj, style: str, *, strength: float = 1.0, split: bool = False,
                     posture_strength: float = 1.0, dynamics_strength: float = 1.0, parts: str = "", mix: str = "",
                     pace: str = "keep", posture: str = "drop", fix_feet: bool = True, model: str = "",
                     joint_map: str = ""):  # fmt: skip
    """Stylize ``obj``'s current action into a new action ``<action>_<style>`` (``mix``, when given, instead of
    ``style``), assigned to ``obj``; returns it. Raises ValueError (no action, a rig that cannot be mapped, an
    unknown style, a clip too short)."""
    import reslgan

    if obj is None or obj.type != "ARMATURE":
        raise ValueError("select an armature (the active object is not one)")
    current = obj.animation_data.action if obj.animation_data else None
    if current is None:
        raise ValueError(f"{obj.name} has no action to stylize")
    wm = context.window_manager
    wm.progress_begin(0, 3)
    try:
        from reslgan.mocap.retarget import drop_tpose_frame

        motion = action_io.read_action(context.scene, obj, current)
        cleaned = drop_tpose_frame(motion)  # as reslgan stylize does; the new action then starts a frame later
        wm.progress_update(1)
        skeleton = bpy.path.abspath(joint_map) if joint_map else "auto"
        style = mix or style
        out = reslgan.stylize_motion(cleaned, style, model=load_model(model), skeleton=skeleton, pace=pace,
                                     posture=posture, fix_feet=fix_feet, strength=strength,
                                     posture_strength=posture_strength if split else None,
                                     dynamics_strength=dynamics_strength if split else None,
                                     parts=parts or None)  # fmt: skip
        wm.progress_update(2)
        current.use_fake_user = True  # kept in the file once the new action replaces it on the armature
        first = action_io.frame_range(current)[0] + motion.n_frames - cleaned.n_frames
        return action_io.write_action(obj, out, f"{current.name}_{style}", first)
    finally:
        wm.progress_end()


class RESLGAN_OT_stylize(bpy.types.Operator):
    """Stylize the active armature's action into a new action (the original is kept)"""

    bl_idname = "reslgan.stylize"
    bl_label = "Stylize"
    bl_options = {"REGISTER", "UNDO"}

    __annotations__ = {"style": StringProperty(name="Style", description="The style to stylize into (the model's "
                                               "styles)"), **_choices()}  # fmt: skip

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "ARMATURE"

    def execute(self, context):
        try:
            new = stylize_armature(context, context.active_object, self.style,
                                   **{name: getattr(self, name) for name in _choices()})  # fmt: skip
        except (ValueError, OSError) as exc:
            message = " ".join(str(exc).split())
            if "joint map" in message:
                message += " (in Blender: the panel's Joint map field)"
            self.report({"ERROR"}, message)
            return {"CANCELLED"}
        self.report({"INFO"}, f"reslgan: {new.name} ({self.mix or self.style}) assigned to "
                              f"{context.active_object.name}")
        return {"FINISHED"}


class RESLGAN_PT_panel(bpy.types.Panel):
    """The sidebar panel: the choices, then Stylize."""

    bl_label = "reslgan"
    bl_idname = "RESLGAN_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "reslgan"

    def draw(self, context):
        settings = context.scene.reslgan
        layout = self.layout
        obj = context.active_object
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
        else:
            action = obj.animation_data.action if obj.animation_data else None
            layout.label(text=f"{obj.name}: {action.name if action else 'no action'}", icon="ARMATURE_DATA")
        layout.prop(settings, "style")
        layout.prop(settings, "mix")
        layout.prop(settings, "strength", slider=True)
        layout.prop(settings, "split")
        if settings.split:
            row = layout.row(align=True)
            row.prop(settings, "posture_strength", slider=True)
            row.prop(settings, "dynamics_strength", slider=True)
        layout.prop(settings, "parts")
        layout.prop(settings, "pace", expand=True)
        layout.prop(settings, "posture", expand=True)
        layout.prop(settings, "fix_feet")
        layout.prop(settings, "model")
        layout.prop(settings, "joint_map")
        op = layout.operator(RESLGAN_OT_stylize.bl_idname, icon="ARMATURE_DATA")
        for name in ("style", *_choices()):
            setattr(op, name, getattr(settings, name))


CLASSES = (ReslganSettings, RESLGAN_OT_stylize, RESLGAN_PT_panel)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.reslgan = PointerProperty(type=ReslganSettings)


def unregister():
    del bpy.types.Scene.reslgan
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
