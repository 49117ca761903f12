"""Perception data: labelled frames rendered by the simulator for detector / instance-segmentation training."""
from tracking_rl.perception.dataset import (
    DEFAULT_RENDER_VARIANTS,
    DatasetFormatError,
    PerceptionDataset,
    extract_labels,
    mask_to_rle,
    render_dataset,
    to_coco,
)

__all__ = [
    "DEFAULT_RENDER_VARIANTS", "DatasetFormatError", "PerceptionDataset", "extract_labels", "mask_to_rle",
    "render_dataset", "to_coco",
]
