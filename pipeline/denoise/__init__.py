"""The denoiser stage: each chosen frame of a method job denoised (Intel Open Image Denoise, the
frame's albedo and normal aux images as its guides), cached by content, and scored like the raw
frame under `denoised.*` metric names (docs/methods.md "After the denoiser")."""
