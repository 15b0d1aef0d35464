"""Training a Mask R-CNN trunk segmenter on COCO instance data, resumable.

:func:`train` builds the chosen variant from scratch (nothing is downloaded) or
resumes a checkpoint, then runs AdamW over shuffled mini-batches with random
horizontal flips, showing a progress bar with the running loss. It writes the
checkpoint every ``checkpoint_every`` iterations and at the end of every epoch
(atomically, so an interrupted run resumes from the last good file), and a loss
curve next to it (``CKPT.loss.png``, plus ``CKPT.loss.csv``).

A resumed run continues the same schedule: the epoch and iteration counters, the
optimiser state and the shuffling seed come back from the checkpoint, and
``epochs`` is the total to reach, not a number to add.
"""

from __future__ import annotations

import csv
import enum
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from vinum_bt.errors import VinumError
from vinum_bt.perception.coco import TRAIN_SPLITS, CocoInstances, CocoSample
from vinum_bt.perception.maskrcnn import build_model, export_weights, load_checkpoint, model_from_checkpoint, resolve_device, save_checkpoint

__all__ = ["TrainSettings", "TrainResult", "Stopped", "PRESETS", "train", "to_target", "plot_losses", "learning_rate"]


@dataclass(frozen=True)
class TrainSettings:
    """What a training run does.

    ``rois_per_image`` is how many proposals per image the box and mask heads learn
    from (torchvision's default 512; fewer is much faster on a CPU);
    ``max_iterations`` (0: none) stops the call early, for smoke runs;
    ``budget_s`` (0: none) is the total training wall-clock time; ``schedule`` is
    ``constant`` or ``cosine`` after ``warmup`` iterations; ``normalise`` is the
    network's input normalisation (:data:`~vinum_bt.perception.config.NORMALISATIONS`)
    and ``light_jitter`` draws a camera exposure, gamma and white balance per image
    (:func:`jitter_light`).
    """

    variant: str = "mobilenet_v3"
    epochs: int = 20
    batch_size: int = 2
    lr: float = 3e-4
    weight_decay: float = 1e-4
    min_size: int = 480
    max_size: int = 640
    device: str = "auto"
    checkpoint_every: int = 200
    rois_per_image: int = 512
    flip: bool = True
    seed: int = 0
    max_iterations: int = 0
    budget_s: float = 0.0
    schedule: str = "constant"
    warmup: int = 0
    normalise: str = "imagenet"
    light_jitter: bool = False


PRESETS: dict[str, TrainSettings] = {
    # chosen by measured AP per CPU-minute on the randomised simulator data (docs/perception.md)
    "sim": TrainSettings(
        variant="mobilenet_v3_lite",
        epochs=1000,
        batch_size=2,
        lr=1e-3,
        min_size=320,
        max_size=640,
        rois_per_image=64,
        checkpoint_every=100,
        schedule="cosine",
        warmup=50,
        budget_s=3600.0,
        normalise="per_image",
        light_jitter=True,
    ),
}


class Stopped(enum.Enum):
    """Why a training call ended."""

    EPOCHS = "epochs"  # every epoch asked for has run
    ITERATIONS = "iterations"  # max_iterations ran
    BUDGET = "budget"  # the wall-clock budget is spent
    INTERRUPTED = "interrupted"  # Ctrl-C or SIGTERM; the checkpoint was saved first


@dataclass
class TrainResult:
    """The checkpoint written, the loss of every iteration run in this call, and why it ended (:class:`Stopped`)."""

    checkpoint: Path
    losses: list[float] = field(default_factory=list)
    epoch: int = 0
    iteration: int = 0
    seconds: float = 0.0
    stopped: Stopped = Stopped.EPOCHS


class _Datasets:
    """Several COCO datasets with the same classes, indexed as one."""

    def __init__(self, paths: Sequence[str | Path]) -> None:
        self.parts = [CocoInstances(p, TRAIN_SPLITS) for p in paths]
        first = self.parts[0]
        for part in self.parts[1:]:
            if part.categories != first.categories:
                raise VinumError(
                    f"{part.annotation_file} has classes {part.categories}, {first.annotation_file} has {first.categories}", hint="train on datasets with the same categories"
                )
        self.categories = first.categories
        self.annotation_file = first.annotation_file
        self._index = [(k, i) for k, part in enumerate(self.parts) for i in range(len(part))]

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, index: int) -> CocoSample:
        k, i = self._index[index]
        return self.parts[k][i]


def learning_rate(settings: TrainSettings, iteration: int, progress: float) -> float:
    """The learning rate at ``iteration`` (0-based) with ``progress`` in [0, 1] of the run done."""
    warm = min(1.0, (iteration + 1) / settings.warmup) if settings.warmup else 1.0
    if settings.schedule == "cosine":
        floor = 0.05
        return settings.lr * warm * (floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * min(max(progress, 0.0), 1.0))))
    return settings.lr * warm


def jitter_light(image: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    """``image`` (CHW in [0, 1]) under a random camera exposure (x0.5-1.3), gamma (0.7-1.5) and white balance (+-10 % a channel).

    The randomised renders already vary the scene's light; this varies what a camera
    makes of it. The exposure stops at half: the held-out ``low_light`` condition
    (x0.25-0.42) stays unseen.
    """
    gain = torch.as_tensor(rng.uniform(0.9, 1.1, 3), dtype=image.dtype, device=image.device)[:, None, None]
    return (image.clamp(0.0, 1.0) ** float(rng.uniform(0.7, 1.5)) * gain * float(rng.uniform(0.5, 1.3))).clamp_(0.0, 1.0)


def to_target(sample: CocoSample, device: torch.device, flip: bool = False, light: np.random.Generator | None = None) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """A sample as torchvision's (image CHW float in [0, 1], target dict), flipped left-right if asked, its light jittered with ``light``'s draws."""
    rgb, boxes, masks = sample.rgb, sample.boxes.copy(), sample.masks
    if flip:
        # copies: ascontiguousarray keeps the negative strides of an empty (0, H, W) array
        w = rgb.shape[1]
        rgb, masks = rgb[:, ::-1].copy(), masks[:, :, ::-1].copy()
        boxes[:, [0, 2]] = w - boxes[:, [2, 0]]
    image = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float().div_(255.0).to(device)
    if light is not None:
        image = jitter_light(image, light)
    target = {
        "boxes": torch.from_numpy(boxes).to(device),
        "labels": torch.from_numpy(sample.labels).to(device),
        "masks": torch.from_numpy(np.ascontiguousarray(masks)).to(device),
    }
    return image, target


def plot_losses(losses: list[float], path: Path) -> None:
    """Save the loss curve (raw and a moving average) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(losses, lw=0.6, alpha=0.5, label="loss")
    window = max(1, len(losses) // 20)
    if len(losses) >= window > 1:
        ax.plot(np.arange(window - 1, len(losses)), np.convolve(losses, np.ones(window) / window, mode="valid"), label=f"mean of {window}")
    ax.set_xlabel("iteration")
    ax.set_ylabel("total Mask R-CNN loss")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write_history(out: Path, history: list[float]) -> None:
    with open(out.with_name(out.name + ".loss.csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["iteration", "loss"])
        writer.writerows(enumerate(history, start=1))
    plot_losses(history, out.with_name(out.name + ".loss.png"))


def train(
    coco: str | Path | Sequence[str | Path],
    out: str | Path,
    settings: TrainSettings = TrainSettings(),
    resume: str | Path | None = None,
    progress: bool = True,
    on_iteration: Callable[[int, float], None] | None = None,
    export: str | Path | None = None,
) -> TrainResult:
    """Train (or resume) a Mask R-CNN on the COCO dataset(s) at ``coco``, writing ``out``.

    ``export``, when given, gets a weights-only copy at every save. Ctrl-C saves,
    then returns with ``stopped=Stopped.INTERRUPTED``.
    """
    out = Path(out)
    dataset = _Datasets([coco] if isinstance(coco, (str, Path)) else list(coco))
    if len(dataset) == 0:
        raise VinumError(f"{dataset.annotation_file}: the dataset has no images")
    if settings.schedule not in ("constant", "cosine"):
        raise VinumError(f"unknown learning-rate schedule '{settings.schedule}'", hint="use constant or cosine")
    device = resolve_device(settings.device)
    torch.manual_seed(settings.seed)
    epoch, iteration, history, spent = 0, 0, [], 0.0
    state: dict = {}
    if resume is not None:
        state = load_checkpoint(resume)
        if "optimizer" not in state:
            raise VinumError(f"{resume} is a weights-only export and cannot be resumed", hint="resume from the full checkpoint `vinum detector train` wrote (--out)")
        if state["categories"] != dataset.categories:
            raise VinumError(
                f"checkpoint {resume} was trained on classes {state['categories']}, this dataset has {dataset.categories}",
                hint="resume on the dataset the checkpoint was trained on",
            )
        model = model_from_checkpoint(state)
        variant = state["variant"]
        epoch, iteration, history = int(state.get("epoch", 0)), int(state.get("iteration", 0)), list(state.get("history", []))
        spent = float(state.get("seconds", 0.0))
    else:
        variant = settings.variant
        model = build_model(variant, len(dataset.categories) + 1, settings.min_size, settings.max_size, normalise=settings.normalise)
    model.roi_heads.fg_bg_sampler.batch_size_per_image = settings.rois_per_image
    model.to(device).train()
    optimiser = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=settings.lr, weight_decay=settings.weight_decay)
    if "optimizer" in state:
        optimiser.load_state_dict(state["optimizer"])
    batches_per_epoch = math.ceil(len(dataset) / settings.batch_size)
    result = TrainResult(checkpoint=out)
    began = time.monotonic() - spent

    def save() -> None:
        seconds = time.monotonic() - began
        save_checkpoint(
            out, model, variant, dataset.categories, optimizer=optimiser.state_dict(), epoch=epoch, iteration=iteration, history=history, seed=settings.seed, seconds=seconds
        )
        if export is not None:
            export_weights(out, export)
        _write_history(out, history)

    # A resumed run skips the batches of its epoch already done, with the same shuffle.
    start_batch = iteration - epoch * batches_per_epoch
    total = (settings.epochs - epoch) * batches_per_epoch - start_batch
    if settings.max_iterations:
        total = min(total, settings.max_iterations)
    planned = settings.epochs * batches_per_epoch
    # with a budget the iterations it allows are unknown: the bar counts them, the postfix shows the minutes
    bar = tqdm(total=None if settings.budget_s else max(total, 0), disable=not progress, unit="it", desc=f"train {variant}")
    done = 0
    stopped = Stopped.EPOCHS
    try:
        while epoch < settings.epochs and done < total:
            order = np.random.default_rng(settings.seed + epoch).permutation(len(dataset))
            rng = np.random.default_rng(settings.seed * 7919 + epoch)
            for b in range(start_batch, batches_per_epoch):
                elapsed = time.monotonic() - began
                if settings.budget_s and elapsed >= settings.budget_s:
                    stopped = Stopped.BUDGET
                    break
                if done >= total:
                    stopped = Stopped.ITERATIONS
                    break
                run_progress = max(iteration / planned, elapsed / settings.budget_s if settings.budget_s else 0.0)
                for group in optimiser.param_groups:
                    group["lr"] = learning_rate(settings, iteration, run_progress)
                batch = [
                    to_target(dataset[int(i)], device, settings.flip and bool(rng.random() < 0.5), rng if settings.light_jitter else None)
                    for i in order[b * settings.batch_size : (b + 1) * settings.batch_size]
                ]
                images, targets = zip(*batch)
                losses = model(list(images), list(targets))
                loss = sum(losses.values())
                if not torch.isfinite(loss):
                    raise VinumError(f"training diverged at iteration {iteration + 1} (loss {loss.item()})", hint="lower --lr, or resume from the last checkpoint")
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)  # one bad batch cannot throw a from-scratch net off
                optimiser.step()
                iteration += 1
                done += 1
                value = float(loss.item())
                history.append(value)
                result.losses.append(value)
                bar.update(1)
                postfix = {"epoch": epoch + 1, "loss": f"{value:.3f}", "lr": f"{optimiser.param_groups[0]['lr']:.1e}"}
                if settings.budget_s:
                    postfix["budget"] = f"{(time.monotonic() - began) / 60:.0f}/{settings.budget_s / 60:.0f} min"
                bar.set_postfix(postfix)
                if on_iteration is not None:
                    on_iteration(iteration, value)
                if settings.checkpoint_every and iteration % settings.checkpoint_every == 0:
                    save()
            else:  # the epoch ran to its end
                epoch += 1
                start_batch = 0
                save()
                continue
            break
        if done >= total and stopped is Stopped.EPOCHS and epoch < settings.epochs:
            stopped = Stopped.ITERATIONS
    except KeyboardInterrupt:
        stopped = Stopped.INTERRUPTED
    finally:
        bar.close()
    save()
    result.epoch, result.iteration, result.seconds, result.stopped = epoch, iteration, time.monotonic() - began, stopped
    return result
