"""Reference motions for AMP: clips in ConsJump's joint order, their file format, importers, keypoint retargeting,
the synthesised built-in library, validation and the weighted samplers the env and the AMP trainer call."""

from consjump.motions.clip import MotionClip, MotionFormatError, load_clip
from consjump.motions.importers import import_amp_for_hardware, import_file, import_motion_imitation
from consjump.motions.library import MotionLibrary, load_clips
from consjump.motions.validate import validate_clip, violations

__all__ = [
    "MotionClip", "MotionFormatError", "MotionLibrary", "import_amp_for_hardware", "import_file",
    "import_motion_imitation", "load_clip", "load_clips", "validate_clip", "violations",
]
