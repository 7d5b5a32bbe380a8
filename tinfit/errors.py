"""The exceptions of tinfit: every error is a `TinfitError`, itself a `ValueError`.

They are created by the extension module under the public name ``tinfit`` so that they
pickle across processes (a Dask worker's error reaches the client intact).
"""

from tinfit._core import InternalError, TinfitError

__all__ = ["TinfitError", "InternalError"]
