"""rootmotion as a Blender extension: "Estimate root" in the 3D view's sidebar.

Select an armature and press the button: its root bone's location keys are replaced by
the estimate, in one undo step, over the action's frames or the range given; the message
names the model's licence. The work is rootmotion's own (:mod:`rootmotion.formats.blender`
reads the armature as FBX and glTF are read, :func:`rootmotion.estimate` estimates,
``set_root_keys`` writes the keys), so the sidebar and ``rootmotion estimate`` agree.
Built into an installable zip by ``python -m rootmotion.blender_addon.build``.
"""

import bpy
from bpy.props import BoolProperty, FloatProperty, IntProperty, PointerProperty, StringProperty


class RootmotionSettings(bpy.types.PropertyGroup):
    model: StringProperty(name="Model", default="default", description="default, or a checkpoint or run folder from rootmotion train")
    plant_feet: BoolProperty(name="Plant feet", default=True, description="hold the feet the network says are down")
    flat_ground: BoolProperty(name="Flat ground", default=True, description="planted feet stand on the floor the model's "
                              "training data stood on; off: at the level the network puts them (stairs, slopes)")
    use_floor: BoolProperty(name="Floor", default=False, description="stand the lowest foot joint at a given height")
    floor: FloatProperty(name="Floor height (cm)", default=0.0)
    frame_start: IntProperty(name="Start", default=0, description="first frame (0 with End 0: the action's frames)")
    frame_end: IntProperty(name="End", default=0)


class ROOTMOTION_OT_estimate_root(bpy.types.Operator):
    """Replace the selected armature's root location keys by rootmotion's estimate"""

    bl_idname = "rootmotion.estimate_root"
    bl_label = "Estimate root"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def execute(self, context):
        import rootmotion
        from rootmotion.errors import RootmotionError
        from rootmotion.estimation import resolve_estimator
        from rootmotion.formats.blender import armature_motion, set_root_keys

        settings = context.scene.rootmotion
        armature = context.active_object
        frames = (settings.frame_start, settings.frame_end) if settings.frame_end > settings.frame_start else None
        try:
            motion = armature_motion(armature, bpy.data.filepath, frames)
            estimator = resolve_estimator(settings.model)
            estimated = rootmotion.estimate(motion, estimator, plant=settings.plant_feet,
                                            ground="flat" if settings.flat_ground else "network",
                                            floor=settings.floor if settings.use_floor else None)
            set_root_keys(armature, estimated, motion.source.first_frame)
        except (RootmotionError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        licence = getattr(estimator, "licence", None) or "its terms are those of the data it was trained on"
        self.report({"INFO"}, f"root of {armature.name} estimated over {motion.num_frames} frames; model {settings.model}: {licence}")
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
        layout.prop(settings, "plant_feet")
        layout.prop(settings, "flat_ground")
        row = layout.row()
        row.prop(settings, "use_floor")
        row.prop(settings, "floor", text="")
        row = layout.row()
        row.prop(settings, "frame_start")
        row.prop(settings, "frame_end")
        layout.operator(ROOTMOTION_OT_estimate_root.bl_idname)


CLASSES = (RootmotionSettings, ROOTMOTION_OT_estimate_root, ROOTMOTION_PT_panel)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.rootmotion = PointerProperty(type=RootmotionSettings)


def unregister():
    del bpy.types.Scene.rootmotion
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
