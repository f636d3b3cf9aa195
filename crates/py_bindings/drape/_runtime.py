"""Mesa's software renderers (llvmpipe, lavapipe) print "XDG_RUNTIME_DIR is invalid or not set"
on every adapter probe when the variable is unset, as on headless machines. Importing this
module gives them a private (0700) directory under the temporary directory, as the ``drape``
command line does; a variable that is already set is left alone."""

from __future__ import annotations

import os
import stat
import tempfile


def provide_runtime_dir() -> None:
    if "XDG_RUNTIME_DIR" in os.environ:
        return
    path = os.path.join(tempfile.gettempdir(), f"drape-runtime-{os.getuid()}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.lstat(path)
    except OSError:
        return
    # Only a directory this user owns and nobody else can enter qualifies (what Mesa checks).
    if stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and st.st_mode & 0o077 == 0:
        os.environ["XDG_RUNTIME_DIR"] = path


provide_runtime_dir()
