"""rootmotion as a Blender extension: "Estimate root" in the 3D view's sidebar.

Select an armature and press the button: its root bone's location keys are replaced by
the estimate, in one undo step, over the action's frames or the range given; the message
names the model's licence, and says where the clip was read as unfamiliar content. The work
is rootmotion's own (:mod:`rootmotion.formats.blender` reads the armature as FBX and glTF are
read, :func:`rootmotion.estimation.estimate.estimated_and_reported` estimates,
``set_root_keys`` writes the keys), so the sidebar and ``rootmotion estimate`` agree.
Built into an installable zip by ``python -m rootmotion.blender_addon.build``.

The code is MIT-licensed; each model carries the terms of the data it was trained on (the
shipped default: non-commercial use only), shown beside its name and in the status line.
"""

import textwrap

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

RIG_PARTS = ("hips", "left_foot", "right_foot", "head", "left_hand", "right_hand")  # enough to match a rig of any names
CHECKPOINT = "CHECKPOINT"  # the model choice that reads a file from rootmotion train
UNKNOWN_TERMS = "its terms are those of the data it was trained on"
_shipped = None  # [(name, path, licence)]: read once; Blender keeps pointers to the enum's strings


def shipped_models() -> list:
    """The models rootmotion ships (every checkpoint in :mod:`rootmotion.pretrained`'s folder,
    the default first, each by its file's name, as ``--model default`` names default.pt) and
    the terms each carries: a model added there appears in the sidebar as it is."""
    global _shipped
    if _shipped is None:
        import pathlib

        from rootmotion import pretrained
        from rootmotion.models.estimator import load_estimator

        paths = sorted(pathlib.Path(pretrained.__file__).parent.glob("*.pt"), key=lambda p: (p.stem != "default", p.stem))
        _shipped = [(path.stem, str(path), load_estimator(path).licence or UNKNOWN_TERMS) for path in paths]
    return _shipped


_items = []


def _model_items(self, context):
    try:
        models = shipped_models()
    except Exception as error:  # noqa: BLE001 -- the panel says what is wrong in one line
        models = []
        note = f"no shipped model: {one_line(error)}"
    else:
        note = UNKNOWN_TERMS
    _items[:] = [(name, name, licence) for name, _, licence in models]
    _items.append((CHECKPOINT, "Checkpoint file", f"a checkpoint or run folder from rootmotion train; {note}"))
    return _items


def one_line(error: BaseException) -> str:
    """What Blender's report shows of an error: its first line, and its kind where it is not rootmotion's own."""
    from_rootmotion = type(error).__module__.startswith("rootmotion")
    text = str(error).strip().splitlines()[0] if str(error).strip() else ""
    if isinstance(error, ImportError):
        return f"a package rootmotion needs is missing ({text}): install the extension built with its dependencies"
    text = text.replace("a joint map (--joint-map FILE)", "the sidebar's Rig fields or a joint map file")
    return text if from_rootmotion and text else f"{type(error).__name__}: {text}" if text else type(error).__name__


class RootmotionSettings(bpy.types.PropertyGroup):
    model: EnumProperty(name="Model", items=_model_items, description="a model rootmotion ships (its terms beside it), or a checkpoint file")
    checkpoint: StringProperty(name="Checkpoint", subtype="FILE_PATH", description="a checkpoint or run folder from rootmotion train")
    plant_feet: BoolProperty(name="Plant feet", default=True, description="hold the feet the network says are down")
    flat_ground: BoolProperty(name="Flat ground", default=True, description="planted feet stand on the floor the model's "
                              "training data stood on; off: at the level the network puts them (stairs, slopes)")
    unfamiliar: EnumProperty(name="Unfamiliar content", default="auto", description="for dance, fights and stunts from another "
                             "studio, unlike the model's training: contacts read from the feet alone and a fusion that leans on the "
                             "stance foot (the default model has it)",
                             items=[("auto", "Auto", "where the feet show contacts the network misses"), ("on", "Always", ""), ("off", "Never", "")])
    use_floor: BoolProperty(name="Floor", default=False, description="stand the lowest foot joint at a given height")
    floor: FloatProperty(name="Floor height (cm)", default=0.0)
    frame_start: IntProperty(name="Start", default=0, description="first frame (0 with End 0: the action's frames)")
    frame_end: IntProperty(name="End", default=0)
    # for a rig whose names do not tell (the command line's --joint-map): empty fields are matched by name and structure
    root_bone: StringProperty(name="Root", description="the bone whose location keys get the estimate (empty: the first bone "
                              "that moves, or the hips where they are not below it)")
    hips: StringProperty(name="Hips", description="the hips (pelvis) bone")
    left_foot: StringProperty(name="Left foot", description="the left ankle (foot) bone")
    right_foot: StringProperty(name="Right foot", description="the right ankle (foot) bone")
    head: StringProperty(name="Head", description="the head bone (the spine runs from the hips to it)")
    left_hand: StringProperty(name="Left hand", description="the left wrist (hand) bone")
    right_hand: StringProperty(name="Right hand", description="the right wrist (hand) bone")
    joint_map: StringProperty(name="Joint map", subtype="FILE_PATH", description="a joint map file (JSON or TOML, as --joint-map "
                              "reads) for the other parts; the fields above win")


def joint_map_of(settings) -> dict:
    """The joint map the sidebar names: its file's, with the bones named in the fields over it."""
    from rootmotion.features.skeletons import load_joint_map

    joint_map = load_joint_map(bpy.path.abspath(settings.joint_map)) if settings.joint_map else {}
    joint_map.update({key: getattr(settings, key) for key in RIG_PARTS if getattr(settings, key)})
    return joint_map


def with_root(motion, bone: str, hips: str | None):
    """``motion`` with ``bone`` as the joint whose keys carry the estimate (the bones below it
    keep theirs); with none named, the hips where they are not below the root that was read
    (an IK control bone that moves)."""
    from rootmotion.errors import InputError

    for name in (bone, hips):
        if name and name not in motion.joint_names:
            raise InputError(f"no bone named {name!r} in the armature", motion.name)
    if not bone and hips and motion.joint_names.index(hips) not in motion.descendants():
        bone = hips
    if not bone or motion.joint_names.index(bone) == motion.root:
        return motion
    joint = motion.joint_names.index(bone)
    translations = motion.local_translations()  # the root read keeps its own keys: an offset that moves
    return motion.replace(root=joint, offsets=translations, root_positions=translations[:, joint].copy())


class _StripAction:
    """An armature animated by NLA strips alone, read and keyed through its strip's action:
    made the active action (the NLA off) while inside, given back to the strip after, so that
    the strip plays the new root keys. A clip that has an active action is left as it is."""

    def __init__(self, armature):
        from rootmotion.errors import InputError

        self.animation = animation = armature.animation_data
        self.strip = None
        if animation is not None and animation.action is not None:
            return
        strips = [s for t in (animation.nla_tracks if animation else []) if not t.mute for s in t.strips if s.action and not s.mute]
        if not strips:
            raise InputError("the armature has no animation (no action, no NLA strip)", armature.name)
        frame = bpy.context.scene.frame_current
        if len({s.action.name for s in strips}) > 1:  # the strip under the playhead
            strips = [s for s in strips if s.frame_start <= frame <= s.frame_end]
        if len({s.action.name for s in strips}) != 1:
            raise InputError("its NLA strips play several actions: make the one to estimate the active action, or stand "
                             "the playhead on its strip", armature.name)
        self.strip = strips[0]

    def __enter__(self) -> str:
        if self.strip is None:
            return ""
        self.use_nla = self.animation.use_nla
        self.animation.action = self.strip.action
        if getattr(self.strip, "action_slot", None) is not None:  # Blender 4.4's slotted actions
            self.animation.action_slot = self.strip.action_slot
        self.animation.use_nla = False
        return f" (NLA strip {self.strip.name!r}: action {self.strip.action.name!r})"

    def __exit__(self, *exception) -> None:
        if self.strip is not None:
            self.animation.action = None
            self.animation.use_nla = self.use_nla


def estimate_root(context) -> str:
    """Put the estimate under the active armature; the status line's message."""
    from rootmotion.errors import InputError
    from rootmotion.estimation import resolve_estimator
    from rootmotion.estimation.estimate import estimated_and_reported
    from rootmotion.estimation.options import EstimateOptions
    from rootmotion.formats.blender import armature_motion, set_root_keys

    settings = context.scene.rootmotion
    armature = context.active_object
    if settings.model == CHECKPOINT:
        if not settings.checkpoint:
            raise InputError("choose the checkpoint file (or a shipped model)")
        model, licence = bpy.path.abspath(settings.checkpoint), None
    else:
        chosen = [(path, licence) for name, path, licence in shipped_models() if name == settings.model]
        if not chosen:
            raise InputError(f"no shipped model named {settings.model!r}: choose another")
        model, licence = chosen[0]
    frames = (settings.frame_start, settings.frame_end) if settings.frame_end > settings.frame_start else None
    joint_map = joint_map_of(settings)
    with _StripAction(armature) as strip:
        motion = with_root(armature_motion(armature, bpy.data.filepath, frames), settings.root_bone, joint_map.get("hips"))
        estimator = resolve_estimator(model)
        options = EstimateOptions(plant=settings.plant_feet, ground="flat" if settings.flat_ground else "network",
                                  floor=settings.floor if settings.use_floor else None, joint_map=joint_map or None,
                                  unfamiliar={"auto": None, "on": True, "off": False}[settings.unfamiliar])
        estimated, checked = estimated_and_reported(motion, estimator, options, motion.name or None)
        set_root_keys(armature, estimated, motion.source.first_frame)
    licence = licence or estimator.licence or UNKNOWN_TERMS
    name = settings.model if settings.model != CHECKPOINT else bpy.path.basename(model)
    read_as = "; read as unfamiliar content (contacts from the feet alone)" if checked.unfamiliar and options.unfamiliar is None else ""
    return (f"{motion.joint_names[motion.root]} of {armature.name} estimated over {motion.num_frames} frames{strip}{read_as}; "
            f"model {name}: {licence}")


class ROOTMOTION_OT_estimate_root(bpy.types.Operator):
    """Replace the selected armature's root location keys by rootmotion's estimate"""

    bl_idname = "rootmotion.estimate_root"
    bl_label = "Estimate root"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def execute(self, context):
        try:
            message = estimate_root(context)
        except Exception as error:  # noqa: BLE001 -- Blender's report is one line; a traceback helps no animator
            self.report({"ERROR"}, one_line(error))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}


class ROOTMOTION_PT_panel(bpy.types.Panel):
    bl_label = "rootmotion"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "rootmotion"

    def draw(self, context):
        settings = context.scene.rootmotion
        layout = self.layout
        layout.prop(settings, "model")
        if settings.model == CHECKPOINT:
            layout.prop(settings, "checkpoint", text="")
        else:
            try:
                licence = next((licence for name, _, licence in shipped_models() if name == settings.model), UNKNOWN_TERMS)
            except Exception as error:  # noqa: BLE001 -- the panel says what is wrong in one line
                layout.label(text=one_line(error), icon="ERROR")
            else:
                layout.label(text=f"Terms: {licence.split(':')[0]}", icon="INFO")  # the whole of it in the model's tooltip and the status line
        layout.prop(settings, "plant_feet")
        layout.prop(settings, "flat_ground")
        layout.prop(settings, "unfamiliar")
        row = layout.row()
        row.prop(settings, "use_floor")
        row.prop(settings, "floor", text="")
        row = layout.row()
        row.prop(settings, "frame_start")
        row.prop(settings, "frame_end")
        rig = layout.box()
        rig.label(text="Rig (where the names do not tell)")
        armature = context.active_object
        for key in ("root_bone", *RIG_PARTS):
            if armature is not None and armature.type == "ARMATURE":
                rig.prop_search(settings, key, armature.data, "bones")
            else:
                rig.prop(settings, key)
        rig.prop(settings, "joint_map")
        layout.operator(ROOTMOTION_OT_estimate_root.bl_idname)


class RootmotionPreferences(bpy.types.AddonPreferences):
    """The extension's description in Preferences: whose terms are whose."""

    bl_idname = __package__

    def draw(self, context):
        layout = self.layout
        layout.label(text="The code of rootmotion is MIT-licensed. Each model carries the terms of the data it was trained on:")
        try:
            models = shipped_models()
        except Exception as error:  # noqa: BLE001
            layout.label(text=one_line(error), icon="ERROR")
            return
        for name, _, licence in models:
            for number, line in enumerate(textwrap.wrap(f"{name}: {licence}", 100)):
                layout.label(text=line, icon="INFO" if number == 0 else "BLANK1")


CLASSES = (RootmotionSettings, ROOTMOTION_OT_estimate_root, ROOTMOTION_PT_panel, RootmotionPreferences)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.rootmotion = PointerProperty(type=RootmotionSettings)


def unregister():
    del bpy.types.Scene.rootmotion
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
