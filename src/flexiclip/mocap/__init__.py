"""Motion from mocap and pose files, retargeted onto a rig's named parts (``--motion FILE``).

Readers (``bvh``, ``openpose``, ``coco``, ``mediapipe``; ``load.load_clip`` picks one)
give a :class:`~flexiclip.mocap.clip.PoseClip` of canonical joints
(``joint_names``); ``retarget`` poses the rig at every frame on the planes of
``planes``; ``key_poses`` turns that into a run's key poses and ``retarget.json``
(``retarget_file``); ``accuracy`` measures how closely a run follows the clip.
``library`` lists the built-in motions and the bundled clips (``recipes``,
``synth``); ``prompt_match`` picks one from a text prompt offline. The package
sits at the motion floor: it reads ``rig`` and ``motion``, never ``train``.
"""
