"""The runner side of monosf-bench: the ``monosf`` command line, experiment definitions, timing."""

from importlib import metadata

try:
    __version__ = metadata.version("monosf-bench")
except metadata.PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+source"
