"""Whether GGUI can render here: a Vulkan loader and a driver (lavapipe on a CPU)."""

from __future__ import annotations

import subprocess
from pathlib import Path

from ..errors import ConfigError


def vulkan_available() -> bool:
    """Whether a Vulkan loader and at least one driver (ICD) are installed."""
    try:
        out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, check=False)
        loader = "libvulkan.so.1" in out.stdout
    except OSError:
        loader = any(Path(d).glob("libvulkan.so.1") for d in ("/usr/lib", "/usr/lib64"))
    icd_dirs = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
    icd = any(any(Path(d).glob("*.json")) for d in icd_dirs if Path(d).is_dir())
    return loader and icd


def check_vulkan() -> None:
    """Stop before simulating when GGUI cannot render (one line, exit 2)."""
    if not vulkan_available():
        raise ConfigError(
            "render",
            "vulkan",
            "no Vulkan driver found; install one with "
            "'apt-get install mesa-vulkan-drivers libvulkan1', or pass --no-render",
        )
