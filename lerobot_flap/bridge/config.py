"""The settings of ``lerobot-flap-convert-bridge`` (``ConvertBridgeConfig``)."""

import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2

from ..errors import check

SKIPPED_FILE = "meta/flap_skipped.json"  # the trajectories a run skipped, with the reasons


@dataclass
class ConvertBridgeConfig:
    """Raw BridgeData V2 trajectories into a LeRobotDataset (each field's comment is its ``--help`` line)."""

    raw_dir: Path | None = None  # the raw BridgeData V2 tree
    repo_id: str = "local/bridge"  # the dataset's repo id
    root: Path | None = None  # where the dataset is written; must not exist unless --resume=true
    image_size: int = 256  # side of the stored (square-resized) images, in pixels
    # keep only these scenes (the first folder under raw_dir), e.g. [toykitchen2]; empty keeps all
    scenes: list[str] = field(default_factory=list)
    # threads decoding, resizing and encoding frames (OpenCV releases the GIL), per process; by default the
    # machine's cores shared among the processes
    num_workers: int | None = None
    # processes converting contiguous shares of the tree into datasets of their own, merged with LeRobot's
    # aggregate_datasets at the end (LeRobot's writer runs in one thread per process); 1 writes directly
    # into root
    num_processes: int = 1
    image_format: str = "jpeg"  # how frames are stored in the parquet files: jpeg, or png (lossless, larger)
    jpeg_quality: int = 95  # JPEG quality (0-100) for image_format=jpeg
    fps: int = 5  # the dataset's frame rate (BridgeData V2 records at 5 Hz)
    # store the cameras as LeRobot video features (LeRobot's encoder and default codec, the hub's usual
    # format): frames are first written losslessly (png) to .<root>.images beside root, then encoded by
    # LeRobot's convert_image_to_video_dataset into root
    video: bool = False
    resume: bool = False  # continue an interrupted conversion

    def workers(self) -> int:
        return self.num_workers or max(1, (os.cpu_count() or 1) // self.num_processes)

    def encode_params(self) -> tuple[str, list[int]]:
        check(self.image_format in ("jpeg", "png"), "image_format", self.image_format, "use jpeg or png")
        if self.image_format == "jpeg":
            check(0 <= self.jpeg_quality <= 100, "jpeg_quality", self.jpeg_quality, "must be within 0..100")
            return ".jpg", [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality]
        return ".png", [cv2.IMWRITE_PNG_COMPRESSION, 1]
