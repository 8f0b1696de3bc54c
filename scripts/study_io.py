"""Input and output of the study scripts (ablation_table.py, permutation_test.py):
a study.json (or its directory) read with errors naming the file, and Markdown
to stdout or to a file written atomically (a temporary beside it, renamed over
it), so an interrupted run never leaves half a table. Python standard library only."""

import json
import os
import sys
import tempfile


def read_study(path, script):
    """(path of the study.json, its parsed object); exits naming `script` and the
    file when it cannot be read or parsed."""
    if os.path.isdir(path):
        path = os.path.join(path, "study.json")
    try:
        with open(path, encoding="utf-8") as f:
            return path, json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"{script}: {path}: {e}")


def write_atomically(path, text):
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix="." + os.path.basename(path) + ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def emit(text, out_path=None):
    """Writes `text` to `out_path` atomically, or to stdout when it is None."""
    if out_path:
        write_atomically(out_path, text)
    else:
        sys.stdout.write(text)
