"""Pure, batched geometry helpers (occlusion, field of view, monocular depth)."""
