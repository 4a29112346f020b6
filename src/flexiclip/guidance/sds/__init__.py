"""flexiclip.guidance.sds: video score distillation with a diffusers text-to-video model.

``video_sds`` (the guidance), ``vae_memory`` (chunked, checkpointed VAE encoding),
``components`` (the five parts of a stack, their dtypes), ``loading`` (from a hub id
or folder) and ``tiny`` (a seeded random stack for tests). Nothing is imported here,
so that importing the package does not import diffusers.
"""
