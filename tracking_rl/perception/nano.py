"""``NanoDetSeg``: a nano one-stage detector with prototype instance masks (YOLO-family head, YOLACT-style masks).

Architecture (``width`` = channel multiplier ``c``; the shipped model uses ``c = 16``):

* backbone: five 3x3 conv-BN-SiLU stages, strides 2, 4, 8, 16 (``c, 2c, 4c, 6c`` channels, two convs per stage
  from stride 4 on);
* neck: the stride-16 map upsampled and added to the stride-8 map (1x1 lateral convs, as in FPN) -> ``P8``;
* head on the stride-8 grid, one prediction per cell (anchor-free, as YOLOv8 / FCOS): objectness logit,
  ``num_classes`` class logits, box distances ``l, t, r, b`` from the cell centre (``softplus(raw) * stride``) and
  ``K`` mask coefficients (``tanh``);
* prototypes: ``K`` maps at stride 2: ``K`` maps at stride 4 from ``P8`` upsampled and added to the stride-4
  backbone map, upsampled again (bilinear) plus a 1x1 projection of the stride-2 map (which gives the masks their
  sharp edges; adding ``K`` channels is far cheaper at that resolution than concatenating features).

An instance's mask logit is ``sum_k coef_k * proto_k`` (YOLACT eq. 1); inside the box it is sampled on the box
grid by RoIAlign (``torchvision.ops.roi_align``), so masks come out as ``M x M`` cells spanning each box, the
chain's convention. Detections: ``score = sigmoid(obj) * max_c sigmoid(cls_c)``, then class-aware NMS
(``torchvision.ops.nms`` over the whole batch in one call, each image and class shifted apart).

The model runs at a fixed *scale*: ``NanoPredictor`` resizes a frame to the width the model was trained at
(``input_width``, aspect kept, the height rounded to a multiple of 16) and maps boxes back, so 640x480 frames
are detected at 128x96.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval
from torchvision.ops import nms, roi_align

STRIDE = 8        # the prediction grid
PROTO_STRIDE = 2  # the prototype maps
MAX_STRIDE = 16   # input sides must be multiples of this


def conv_bn(cin: int, cout: int, k: int = 3, s: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, s, k // 2, bias=False), nn.BatchNorm2d(cout), nn.SiLU(inplace=True))


class NanoDetSeg(nn.Module):
    """Images ``float [B, 3, H, W]`` in ``[0, 1]`` -> ``(head [B, 5 + C + K, H/8, W/8], protos [B, K, H/2, W/2])``.

    Head channels: 0 objectness logit, ``1 .. C`` class logits, ``C+1 .. C+4`` raw box distances, the rest mask
    coefficients (pre-``tanh``). ``decode_boxes`` turns the distances into xyxy pixels.
    """

    def __init__(self, num_classes: int = 1, width: int = 16, num_protos: int = 8):
        super().__init__()
        c = int(width)
        self.num_classes, self.width, self.num_protos = int(num_classes), c, int(num_protos)
        k = self.num_protos
        self.s2 = conv_bn(3, c, 3, 2)
        self.s4 = nn.Sequential(conv_bn(c, 2 * c, 3, 2), conv_bn(2 * c, 2 * c))
        self.s8 = nn.Sequential(conv_bn(2 * c, 4 * c, 3, 2), conv_bn(4 * c, 4 * c))
        self.s16 = nn.Sequential(conv_bn(4 * c, 6 * c, 3, 2), conv_bn(6 * c, 6 * c))
        # FPN-style additive lateral connections (a concatenation costs a full copy at each resolution)
        self.lat8, self.top16 = nn.Conv2d(4 * c, 4 * c, 1), nn.Conv2d(6 * c, 4 * c, 1)
        self.neck = conv_bn(4 * c, 4 * c)
        self.head = nn.Sequential(conv_bn(4 * c, 4 * c), nn.Conv2d(4 * c, 5 + self.num_classes + k, 1))
        self.lat4, self.top8 = nn.Conv2d(2 * c, 2 * c, 1), nn.Conv2d(4 * c, 2 * c, 1)
        self.proto4 = nn.Sequential(conv_bn(2 * c, 2 * c), nn.Conv2d(2 * c, k, 1))
        self.proto2 = nn.Conv2d(c, k, 1)  # the stride-2 skip: K channels added at full prototype resolution
        with torch.no_grad():  # start with few positives: objectness prior 0.01 (RetinaNet's initialisation)
            bias = self.head[-1].bias
            bias.zero_()
            bias[0] = bias[1:1 + self.num_classes] = -math.log(99.0)

    def forward(self, x: torch.Tensor, protos: bool = True) -> tuple[torch.Tensor, torch.Tensor | None]:
        f2 = self.s2(x)
        f4 = self.s4(f2)
        f8 = self.s8(f4)
        f16 = self.s16(f8)
        p8 = self.neck(F.silu(self.lat8(f8) + up2(self.top16(f16))))
        head = self.head(p8)
        if not protos:  # boxes only: the prototype branch is skipped
            return head, None
        m4 = self.proto4(F.silu(self.lat4(f4) + up2(self.top8(p8))))
        protos = self.proto2(f2) + F.interpolate(m4, scale_factor=2.0, mode="bilinear", align_corners=False)
        return head, protos

    # ------------------------------------------------------------------ head layout
    def split(self, head: torch.Tensor):
        """``head [B, ch, h, w]`` -> ``(obj [B, N], cls [B, N, C], dist [B, N, 4], coef [B, N, K])``, cells row-major."""
        c = self.num_classes
        flat = head.flatten(2).transpose(1, 2)  # [B, N, ch]
        return flat[..., 0], flat[..., 1:1 + c], flat[..., 1 + c:5 + c], torch.tanh(flat[..., 5 + c:])


def up2(x: torch.Tensor) -> torch.Tensor:
    """Nearest-neighbour 2x upsampling by a broadcast view + copy (fast in any memory format, unlike
    ``F.interpolate(mode="nearest")`` on some layouts)."""
    b, c, h, w = x.shape
    return x[:, :, :, None, :, None].expand(b, c, h, 2, w, 2).reshape(b, c, 2 * h, 2 * w)


def cell_centres(h: int, w: int, stride: int = STRIDE, device=None) -> torch.Tensor:
    """Pixel centres ``[h * w, 2]`` (x, y) of the cells of an ``h x w`` grid of ``stride`` px, row-major."""
    ys, xs = torch.meshgrid(torch.arange(h, device=device), torch.arange(w, device=device), indexing="ij")
    return torch.stack([xs.flatten(), ys.flatten()], -1).float().add(0.5).mul(stride)


def decode_boxes(dist: torch.Tensor, centres: torch.Tensor, stride: int = STRIDE) -> torch.Tensor:
    """Raw distances ``[..., N, 4]`` (l, t, r, b) -> xyxy pixels: ``centre -/+ softplus(raw) * stride``."""
    d = F.softplus(dist) * stride
    return torch.cat([centres - d[..., :2], centres + d[..., 2:]], -1)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def fuse_conv_bn(model: nn.Module) -> nn.Module:
    """Fold every ``Conv2d`` + ``BatchNorm2d`` pair of ``conv_bn`` blocks into one conv (inference only, in place)."""
    for mod in model.modules():
        if isinstance(mod, nn.Sequential) and len(mod) == 3 and isinstance(mod[0], nn.Conv2d) \
                and isinstance(mod[1], nn.BatchNorm2d):
            mod[0] = fuse_conv_bn_eval(mod[0].eval(), mod[1].eval())
            mod[1] = nn.Identity()
    return model


def postprocess(model: NanoDetSeg, head: torch.Tensor, protos: torch.Tensor, *, conf: float, iou: float,
                max_det: int, mask_size: int, pre_nms: int = 100, image_size: tuple[int, int] | None = None,
                with_masks: bool = True) -> dict[str, torch.Tensor]:
    """Raw outputs -> the padded predictor contract (``tracking_rl.perception.predictor``), batched.

    Cells with ``score = sigmoid(obj) * max_c sigmoid(cls_c) > conf`` (at most ``pre_nms`` per image, best first)
    are decoded, clipped to ``image_size`` = ``(H, W)`` of the network input, and suppressed by class-aware NMS at
    IoU ``iou`` (one ``nms`` call for the batch: the group of a box is ``image * C + class``); each image
    keeps its best ``max_det``. ``obj_prob = sigmoid(obj)``, ``cls_prob = sigmoid(cls)`` of the arg-max class.
    Masks: ``sigmoid(coef . RoIAlign(protos, box))`` on the ``mask_size`` box grid (one bilinear sample per cell:
    the prototypes are at stride 2, so a 28-cell grid over a box samples them more densely than they vary).
    """
    b, _, gh, gw = head.shape
    dev = head.device
    obj, cls, dist, coef = model.split(head)
    obj_p = obj.sigmoid()
    cls_p, labels = cls.sigmoid().max(-1)
    score = obj_p * cls_p  # [B, N]
    k = min(pre_nms, score.shape[1])
    top, idx = score.topk(k, dim=1)  # [B, k]
    keep = top > conf
    img = torch.arange(b, device=dev)[:, None].expand(b, k)[keep]
    cell = idx[keep]
    centres = cell_centres(gh, gw, STRIDE, dev)[cell]
    boxes = decode_boxes(dist[img, cell], centres)
    if image_size is not None:
        h, w = image_size
        boxes = torch.stack([boxes[:, 0].clamp(0, w), boxes[:, 1].clamp(0, h),
                             boxes[:, 2].clamp(0, w), boxes[:, 3].clamp(0, h)], -1)
    s = top[keep]
    lab = labels[img, cell]
    # class-aware NMS over the whole batch in one call: each (image, class) group is shifted to its own region
    # (the coordinate trick of torchvision's batched_nms, which loops over the groups on CPU for this many boxes)
    group = (img * model.num_classes + lab).to(boxes.dtype)
    shift = group * (boxes.max() + 1.0) if boxes.numel() else group
    kept = nms(boxes + shift[:, None], s, iou)  # sorted by decreasing score
    kept = kept[torch.argsort(img[kept], stable=True)]  # by image, best first within each
    ki = img[kept]
    first = torch.searchsorted(ki, torch.arange(b, device=dev))
    rank = torch.arange(kept.numel(), device=dev) - first[ki]
    sel = rank < max_det
    kept, ki, rank = kept[sel], ki[sel], rank[sel]
    out = {
        "boxes": torch.zeros(b, max_det, 4, device=dev), "obj_prob": torch.zeros(b, max_det, device=dev),
        "cls_prob": torch.zeros(b, max_det, device=dev),
        "labels": torch.zeros(b, max_det, dtype=torch.int64, device=dev),
        "valid": torch.zeros(b, max_det, dtype=torch.bool, device=dev),
    }
    out["boxes"][ki, rank] = boxes[kept]
    out["obj_prob"][ki, rank] = obj_p[ki, cell[kept]]
    out["cls_prob"][ki, rank] = cls_p[ki, cell[kept]]
    out["labels"][ki, rank] = lab[kept]
    out["valid"][ki, rank] = True
    if with_masks:
        m = mask_size
        prob = torch.zeros(b, max_det, m, m, device=dev)
        if kept.numel():
            rois = torch.cat([ki[:, None].to(boxes.dtype), boxes[kept]], 1)
            feats = roi_align(protos, rois, (m, m), spatial_scale=1.0 / PROTO_STRIDE, sampling_ratio=1, aligned=True)
            prob[ki, rank] = torch.einsum("nk,nkij->nij", coef[ki, cell[kept]], feats).sigmoid()
        out["mask_prob"], out["masks"] = prob, prob >= 0.5
    return out
