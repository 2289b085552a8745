"""The SMPL 24-joint skeleton, shipped as numbers so AMASS files load without the body model.

AMASS stores joint rotations only; the bone lengths live in the SMPL model (``J_regressor @
v_template`` plus shape blend shapes driven by ``betas``), which its licence keeps out of
this package. We ship the joint locations of one body instead and use them for every clip:
shape (``betas``) is ignored, so every subject gets the same skeleton.

Which body. The rest positions below are the 24 SMPL joints of the **male SMPL model with
betas = 0** (``basicModel_m_lbs_10_207_0_v1.0.0``; its body is also SMPL+H's male body), in
metres, in SMPL's model frame (Y up, the body facing +Z, its left at +X), T-pose. They were
copied from a public C++ file, ``SimpleHierarchy.cpp`` (a DirectX SMPL skinning demo whose
repository our code index does not name), where they are hard-coded as the active table
after a commented-out female table. That the table is the male mean shape is checked by its
pelvis, which matches two attributed sources to the last printed digit:

- isarandi/PosePile, ``posepile/ds/surreal/main.py``: ``root_male = [-0.00217368,
  -0.24078917, 0.02858379]`` (and ``root_female`` equal to the other table's pelvis);
- Xinyu-Yi/TransPose (``config.py`` loads ``models/SMPL_male.pkl``), whose companion code
  uses ``tran_offset = [-0.00217368, -0.240789175, 0.028583793]``, "smpl root offset in
  mean shape".

The male body stands about 10 cm taller than SMPL's female one; no neutral-model table was
found. Bone lengths here are good to the body's proportions, not to any AMASS subject.

``PELVIS_REST`` matters beyond the skeleton: SMPL rotates the body about the pelvis joint,
which sits at ``PELVIS_REST`` in the model frame, and AMASS ``trans`` moves the model's
origin, so the pelvis is at ``trans + PELVIS_REST`` whatever the orientation.
"""

from __future__ import annotations

import numpy as np

JOINT_NAMES: list[str] = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee",
    "spine2", "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot",
    "neck", "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hand", "right_hand",
]  # fmt: skip

# SMPL's kinematic tree (its kintree_table), parents first.
PARENTS = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21])

# (24, 3) metres, SMPL model frame, male, betas = 0 (source in the module docstring).
REST_POSITIONS = np.array(
    [
        [-0.00217368, -0.24078917, 0.02858379],  # pelvis
        [0.05640767, -0.32306921, 0.01091971],  # left_hip
        [-0.06248341, -0.33130245, 0.01504126],  # right_hip
        [0.00226577, -0.11638562, -0.00980143],  # spine1
        [0.09985910, -0.70953867, 0.01895671],  # left_knee
        [-0.10574003, -0.71499033, 0.01019822],  # right_knee
        [0.00675421, 0.02157077, 0.01701890],  # spine2
        [0.08506877, -1.13641306, -0.01847128],  # left_ankle
        [-0.08668449, -1.13503592, -0.02436345],  # right_ankle
        [0.00448962, 0.07760317, 0.01987394],  # spine3
        [0.12612313, -1.19669901, 0.10357114],  # left_foot
        [-0.12152436, -1.19714148, 0.10595984],  # right_foot
        [-0.00890056, 0.28923869, -0.01359363],  # neck
        [0.07619210, 0.19160286, 0.00097577],  # left_collar
        [-0.07846403, 0.19007550, -0.00383344],  # right_collar
        [0.00121265, 0.37817605, 0.03681623],  # head
        [0.19911348, 0.23680795, -0.01807023],  # left_shoulder
        [-0.19169234, 0.23692877, -0.01230551],  # right_shoulder
        [0.45444538, 0.22115892, -0.04101671],  # left_elbow
        [-0.45181985, 0.22255948, -0.04357424],  # right_elbow
        [0.72015463, 0.23385703, -0.04839145],  # left_wrist
        [-0.72092823, 0.22935320, -0.04960101],  # right_wrist
        [0.80684518, 0.22322100, -0.06398574],  # left_hand
        [-0.80968199, 0.22070164, -0.05970808],  # right_hand
    ]
)

PELVIS_REST = REST_POSITIONS[0].copy()

# (24, 3) centimetres: each joint's rest position relative to its parent; the pelvis's is
# its own rest position (unused by Motion, whose root_positions replace it).
OFFSETS = 100.0 * np.where(PARENTS[:, None] >= 0, REST_POSITIONS - REST_POSITIONS[PARENTS], REST_POSITIONS)

for _array in (PARENTS, REST_POSITIONS, PELVIS_REST, OFFSETS):
    _array.setflags(write=False)
del _array
