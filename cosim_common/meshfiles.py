"""Reading mesh files with meshio quietly: meshio prints its own messages and, for a file it cannot parse,
exits the process (`sys.exit`), which would end a solver or the master with a half-line of text."""
from __future__ import annotations

import contextlib
import io


class MeshFileError(ValueError):
    """The file is not a mesh meshio can read; the message is one line (the reason, without the path)."""


def read(path: str):
    import meshio
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured), contextlib.redirect_stderr(captured):
            return meshio.read(path)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - meshio raises many types, or exits
        text = " ".join(str(exc).split()) if not isinstance(exc, SystemExit) else ""
        text = text or " ".join(captured.getvalue().replace("Error:", "").split()) or repr(exc)
        raise MeshFileError(text.replace(str(path), "the file")) from None
