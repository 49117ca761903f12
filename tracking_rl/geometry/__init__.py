"""Pure, batched geometry: the camera model (``camera``), the disc shadow test (``shadow``), time to occlusion
(``time_to_occlusion``), field-of-view exit and depth (``fov``) and the polynomial first roots they share (``roots``)."""
