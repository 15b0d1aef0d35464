"""Mask R-CNN trunk segmenters (torchvision), built from scratch or from a checkpoint.

The paper segments trunks with a Detectron2 Mask R-CNN. Here two torchvision models
share one code path:

``resnet50_fpn_v2``
    torchvision's ``maskrcnn_resnet50_fpn_v2``, the same class of model as the paper's;
``mobilenet_v3``
    a light Mask R-CNN on a MobileNetV3-Large FPN backbone (torchvision has the
    Faster R-CNN of it; the mask head is added here), with extra tall anchors for
    thin trunks and 300 proposals per image at test time; usable on a CPU. Like
    torchvision's, its FPN reads two stride-32 maps only;
``mobilenet_v3_lite``
    the one that trains on a CPU (docs/perception.md, the measured comparison):
    the MobileNetV3-Large features read at strides 8, 16 and 32 (a trunk 10 px wide
    is more than one cell of the finest map), a 64-channel FPN, box and mask heads
    of 64 channels (256-wide box MLP), anchors of aspect ratio 1 to 16 (tall, thin
    trunks), 600/300 proposals in training and 300/100 at test time.

Each takes ``normalise``: ``imagenet`` (torchvision's fixed per-channel mean and std)
or ``per_image`` (:class:`PerImageTransform`: every image scaled to zero mean and unit
standard deviation over all its pixels, before the network sees it, in training and at
inference alike). With ``per_image`` a dim or fog-washed frame reaches the network with
the contrast of a bright, clear one, and the colours keep their relative balance; the
checkpoint records which one the weights were trained with.

Nothing is ever downloaded: models are built with ``weights=None`` and
``weights_backbone=None`` and get their weights from a checkpoint written by
:mod:`vinum_bt.perception.train`. A checkpoint is a ``torch.save`` dict (loaded with
``weights_only=True``) holding the format tag, variant, class names, the network's
input size and the state dict, plus the optimiser state and progress for resuming.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torchvision.models import mobilenet_v3_large
from torchvision.models.detection import MaskRCNN, maskrcnn_resnet50_fpn_v2
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN, mobilenet_backbone
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor
from torchvision.models.detection.transform import GeneralizedRCNNTransform
from torchvision.ops.feature_pyramid_network import LastLevelMaxPool

from vinum_bt.errors import Position, VinumError
from vinum_bt.perception.config import NORMALISATIONS, VARIANTS, MaskRCNNConfig
from vinum_bt.perception.segmenter import Instance

__all__ = [
    "CHECKPOINT_FORMAT",
    "PerImageTransform",
    "build_model",
    "resolve_device",
    "load_checkpoint",
    "save_checkpoint",
    "export_weights",
    "model_from_checkpoint",
    "cache_dir",
    "cached_model",
    "MaskRCNNSegmenter",
]

CHECKPOINT_FORMAT = "vinum_bt.maskrcnn/1"
_LITE_CHANNELS = 64


class PerImageTransform(GeneralizedRCNNTransform):
    """torchvision's resize-and-batch transform, normalising each image by its own mean and standard deviation."""

    def normalize(self, image: torch.Tensor) -> torch.Tensor:
        return (image - image.mean()) / image.std().clamp_min(1e-3)


def normalisation_of(model: MaskRCNN) -> str:
    """The ``normalise`` option ``model`` was built with."""
    return "per_image" if isinstance(model.transform, PerImageTransform) else "imagenet"


def cache_dir() -> Path:
    """Where trained models and generated datasets are kept (see the module docstring)."""
    if os.environ.get("VINUM_CACHE"):
        return Path(os.environ["VINUM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "vinum_bt"


def cached_model(name: str = "sim") -> Path:
    """The path of the cached model ``name`` (it may not exist yet)."""
    return cache_dir() / "detector" / f"{name}.pt"


def _lite(num_classes: int, common: dict[str, Any]) -> MaskRCNN:
    features = mobilenet_v3_large(weights=None, norm_layer=nn.BatchNorm2d).features
    # the last block before each downsampling (strides 8 and 16) and the last one (32)
    strided = [i for i, b in enumerate(features) if getattr(b, "_is_cn", False)]
    taps = [strided[2] - 1, strided[3] - 1, len(features) - 1]
    in_channels = [features[i].out_channels for i in taps]
    backbone = BackboneWithFPN(features, {str(i): str(k) for k, i in enumerate(taps)}, in_channels, _LITE_CHANNELS, extra_blocks=LastLevelMaxPool())
    anchors = AnchorGenerator(sizes=((16, 24), (32, 48), (64, 96), (128, 256)), aspect_ratios=((1.0, 2.0, 4.0, 8.0, 16.0),) * 4)
    return MaskRCNN(
        backbone,
        rpn_anchor_generator=anchors,
        rpn_pre_nms_top_n_train=600,
        rpn_post_nms_top_n_train=300,
        rpn_pre_nms_top_n_test=300,
        rpn_post_nms_top_n_test=100,
        box_head=TwoMLPHead(_LITE_CHANNELS * 7 * 7, 256),
        box_predictor=FastRCNNPredictor(256, num_classes),
        mask_head=MaskRCNNHeads(_LITE_CHANNELS, (_LITE_CHANNELS,) * 4, 1),
        mask_predictor=MaskRCNNPredictor(_LITE_CHANNELS, _LITE_CHANNELS, num_classes),
        num_classes=None,
        **common,
    )


def build_model(
    variant: str, num_classes: int, min_size: int = 480, max_size: int = 640, score_threshold: float = 0.05, detections_per_img: int = 100, normalise: str = "imagenet"
) -> MaskRCNN:
    """A randomly initialised Mask R-CNN of ``variant`` with ``num_classes`` (background included), normalising its input by ``normalise``."""
    if normalise not in NORMALISATIONS:
        raise VinumError(f"unknown input normalisation '{normalise}'", hint=f"use one of {', '.join(NORMALISATIONS)}")
    model = _network(variant, num_classes, min_size, max_size, score_threshold, detections_per_img)
    if normalise == "per_image":
        t = model.transform
        model.transform = PerImageTransform(t.min_size, t.max_size, t.image_mean, t.image_std, size_divisible=t.size_divisible, fixed_size=t.fixed_size)
    return model


def _network(variant: str, num_classes: int, min_size: int, max_size: int, score_threshold: float, detections_per_img: int) -> MaskRCNN:
    common: dict[str, Any] = dict(
        num_classes=num_classes,
        min_size=min_size,
        max_size=max_size,
        box_score_thresh=score_threshold,
        box_detections_per_img=detections_per_img,
    )
    if variant == "resnet50_fpn_v2":
        return maskrcnn_resnet50_fpn_v2(weights=None, weights_backbone=None, **common)
    if variant == "mobilenet_v3":
        backbone = mobilenet_backbone(backbone_name="mobilenet_v3_large", weights=None, fpn=True, trainable_layers=6, norm_layer=nn.BatchNorm2d)
        anchors = AnchorGenerator(sizes=((32, 64, 128, 256, 512),) * 3, aspect_ratios=((0.5, 1.0, 2.0, 4.0),) * 3)
        # A row view holds a few trunks: 300 proposals after NMS (not 1000) keep the box
        # head, the costliest part of a CPU forward pass, a third of the work.
        return MaskRCNN(backbone, rpn_anchor_generator=anchors, rpn_pre_nms_top_n_test=600, rpn_post_nms_top_n_test=300, **common)
    if variant == "mobilenet_v3_lite":
        return _lite(num_classes, {k: v for k, v in common.items() if k != "num_classes"})
    raise VinumError(f"unknown Mask R-CNN variant '{variant}'", hint=f"use one of {', '.join(VARIANTS)}")


def resolve_device(name: str) -> torch.device:
    """``auto`` -> CUDA when available else CPU; ``cuda`` without a GPU is a user error."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError:
        raise VinumError(f"unknown device '{name}'", hint="use auto, cpu, cuda or cuda:N") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise VinumError(f"device '{name}' asked for but no CUDA GPU is available", hint="use --device cpu (or auto)")
    return device


def save_checkpoint(path: Path, model: MaskRCNN, variant: str, categories: list[str], **extra: Any) -> None:
    """Write a checkpoint atomically (a partial file never replaces a good one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "variant": variant,
        "categories": list(categories),
        "min_size": int(model.transform.min_size[0]),
        "max_size": int(model.transform.max_size),
        "normalise": normalisation_of(model),
        "model": model.state_dict(),
        **extra,
    }
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


_WEIGHTS_KEYS = ("format", "variant", "categories", "min_size", "max_size", "normalise", "model", "iteration", "epoch", "seconds")


def export_weights(checkpoint: str | Path, out: str | Path) -> Path:
    """Write the weights-only copy of ``checkpoint`` (no optimiser state or history) to ``out``."""
    data = load_checkpoint(checkpoint)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    torch.save({k: v for k, v in data.items() if k in _WEIGHTS_KEYS}, tmp)
    tmp.replace(out)
    return out


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint`; a bad file is a :class:`VinumError`."""
    p = Path(path)
    if not p.is_file():
        raise VinumError(f"checkpoint not found: {p}", where=Position(str(p)), hint="train one with `vinum detector train --coco DIR --out CKPT`")
    try:
        data = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a corrupt or foreign file
        raise VinumError(
            f"cannot read checkpoint {p}: {type(exc).__name__}: {(str(exc).strip().splitlines() or [''])[0]}",
            where=Position(str(p)),
            hint="pass a file written by `vinum detector train`",
        ) from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise VinumError(f"{p} is not a vinum detector checkpoint", where=Position(str(p)), hint="pass a file written by `vinum detector train`")
    return data


def model_from_checkpoint(data: dict[str, Any], **sizes: Any) -> MaskRCNN:
    """The network of a loaded checkpoint; ``sizes`` override build options (``min_size``, ...)."""
    options = {"min_size": data["min_size"], "max_size": data["max_size"], "normalise": data.get("normalise", "imagenet"), **sizes}
    model = build_model(data["variant"], len(data["categories"]) + 1, **options)
    try:
        model.load_state_dict(data["model"])
    except RuntimeError as exc:
        raise VinumError(
            f"checkpoint weights do not fit a {data['variant']} model: {str(exc).splitlines()[0]}",
            hint="the checkpoint's variant and classes must match the file it was trained as",
        ) from None
    return model


class MaskRCNNSegmenter:
    """A :class:`~vinum_bt.perception.segmenter.Segmenter` running a trained Mask R-CNN.

    The checkpoint decides the variant; a ``config.variant`` that differs is an error,
    so a config never silently runs something else. No ``config.checkpoint`` means
    the cached simulator model (``vinum detector train --preset sim``);
    ``config.threads`` (0: torch's default) sets torch's CPU threads for the process.
    ``slow`` is True on a CPU.
    """

    def __init__(self, config: MaskRCNNConfig, name: str = "maskrcnn") -> None:
        if not config.checkpoint:
            cached = cached_model("sim")
            if not cached.is_file():
                raise VinumError(
                    f"no trained Mask R-CNN: the cached simulator model {cached} does not exist",
                    where=Position(str(cached)),
                    hint="make it with `vinum detector train --preset sim` (or pass checkpoint=PATH)",
                )
            config = replace(config, checkpoint=str(cached))
        if config.threads:
            torch.set_num_threads(config.threads)
        data = load_checkpoint(config.checkpoint)
        if config.variant and data["variant"] != config.variant:
            raise VinumError(
                f"checkpoint {config.checkpoint} holds a {data['variant']} model, the config asks for {config.variant}",
                hint=f"set variant: {data['variant']} (CLI: --variant {data['variant']})",
            )
        self.name = name
        self.config = config
        self.categories: list[str] = list(data["categories"])
        self.device = resolve_device(config.device)
        self.slow = self.device.type == "cpu"
        sizes = {k: v for k, v in (("min_size", config.min_size), ("max_size", config.max_size)) if v}
        self.model = model_from_checkpoint(data, score_threshold=config.score_threshold, detections_per_img=config.detections_per_img, **sizes)
        self.model.eval().to(self.device)

    def segment(self, rgb: np.ndarray) -> list[Instance]:
        """Instances scoring at least ``score_threshold``, masks cut at ``mask_threshold``."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"expected an HxWx3 uint8 RGB image, got {rgb.dtype} {rgb.shape}")
        image = torch.from_numpy(np.ascontiguousarray(rgb)).to(self.device).permute(2, 0, 1).float().div_(255.0)
        with torch.inference_mode():
            out = self.model([image])[0]
        masks = (out["masks"][:, 0] > self.config.mask_threshold).cpu().numpy()
        boxes = out["boxes"].cpu().numpy()
        # torchvision pastes each mask into a slightly enlarged box; keep the
        # Instance contract (the mask lies inside its box)
        inside = np.zeros_like(masks)
        for i, (x0, y0, x1, y1) in enumerate(boxes):
            inside[i, int(y0) : int(np.ceil(y1)), int(x0) : int(np.ceil(x1))] = True
        masks &= inside
        scores = out["scores"].cpu().numpy()
        labels = out["labels"].cpu().numpy()
        return [
            Instance(
                mask=masks[i],
                box=(float(boxes[i][0]), float(boxes[i][1]), float(boxes[i][2]), float(boxes[i][3])),
                score=float(scores[i]),
                label=self.categories[int(labels[i]) - 1],
            )
            for i in range(len(scores))
            if masks[i].any()
        ]
