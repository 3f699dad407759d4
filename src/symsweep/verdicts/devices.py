"""Where the discriminator trains: ``discriminator.device`` as a torch device.

``auto`` takes a GPU when torch sees one and the CPU otherwise, so one config runs on a
laptop and on a GPU node alike. ``cuda`` (or ``cuda:N``) is a demand: without that GPU the
sweep stops before any work with an error naming the field, rather than falling back to a
CPU run that would take hours where minutes were planned. The choice changes how fast a
cell trains, not what it decides (results agree within the verdict's interval), so it is
left out of the cache keys, like the thread count.
"""

from __future__ import annotations

import torch

from symsweep.util.errors import ConfigError

#: What ``discriminator.device`` accepts (``cuda:N`` too, for one of several GPUs).
DEVICE_CHOICES = ("auto", "cpu", "cuda")


def resolve_device(name: str, field: str = "discriminator.device") -> torch.device:
    """The torch device ``name`` asks for on this machine; ConfigError if it cannot be had."""
    name = str(name).strip().lower()
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    if name == "cuda" or name.startswith("cuda:"):
        index = name.partition(":")[2]
        if index and not index.isdigit():
            raise ConfigError(f"{field}={name}: a GPU is named cuda or cuda:N with N a number")
        if not torch.cuda.is_available():
            built = f"built with CUDA {torch.version.cuda}" if torch.version.cuda else "a CPU-only build"
            raise ConfigError(f"{field}={name}, but torch sees no GPU here (torch {torch.__version__}, {built}); "
                              f"use {field}=auto to fall back to the CPU, or {field}=cpu")
        if index and int(index) >= torch.cuda.device_count():
            raise ConfigError(f"{field}={name}, but torch sees only {torch.cuda.device_count()} GPU(s) "
                              f"(cuda:0 .. cuda:{torch.cuda.device_count() - 1})")
        return torch.device(name)
    raise ConfigError(f"{field} must be one of {', '.join(DEVICE_CHOICES)} (or cuda:N), got {name!r}")
