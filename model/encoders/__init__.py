"""Text and video encoders behind two small interfaces, one module each, and the loaders of the real ones.

- model/encoders/text.py: :class:`~model.encoders.text.TextEncoder` and the stand-in ``HashTextEncoder``.
- model/encoders/video.py: :class:`~model.encoders.video.VideoAutoencoder`, the Wan VAE geometry and the stand-in
  ``PatchVAE``.
- model/encoders/pretrained.py: ``load_wan_vae`` and ``load_umt5`` from user paths (nothing downloads).
"""
