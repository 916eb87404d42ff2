"""A content-addressed blob store in a directory: ``ROOT/ab/abcdef...`` (SHA-256 hex).

Writes go to a temporary file renamed into place, so a blob is whole or absent.
A hash that is not 64 lower-case hex digits is refused before any path is built,
so no name can reach outside the root.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

_HASH = re.compile(r"^[0-9a-f]{64}$")


class BlobNotFoundError(KeyError):
    pass


class BlobStore:
    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def _path(self, digest: str) -> Path:
        if not isinstance(digest, str) or not _HASH.match(digest):
            raise BlobNotFoundError(f"not a blob hash: {digest!r}")
        return self.root / digest[:2] / digest

    def put(self, data: bytes) -> str:
        """Store ``data``; return its SHA-256 hex digest (idempotent)."""
        digest = hashlib.sha256(data).hexdigest()
        path = self._path(digest)
        if path.exists():
            return digest
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return digest

    def get(self, digest: str) -> bytes:
        path = self._path(digest)
        try:
            return path.read_bytes()
        except FileNotFoundError:
            raise BlobNotFoundError(f"no blob {digest}") from None

    def delete(self, digest: str) -> bool:
        """Remove a blob; whether it was there. The caller makes sure no row refers to it."""
        try:
            self._path(digest).unlink()
        except FileNotFoundError:
            return False
        return True

    def __contains__(self, digest: object) -> bool:
        return isinstance(digest, str) and bool(_HASH.match(digest)) and self._path(digest).exists()
