"""What the beeloop scripts share (installed beside them in share/beeloop/python):
matplotlib on the Agg backend, or one line naming the missing package;
reading an input file, where a missing or unreadable file is one line for the
user (BadInput, exit 2), not a traceback; and writing a result atomically.
"""
import csv
import io
import json
import math
import os
import sys
import tempfile


class BadInput(Exception):
    """Input a script cannot read: one line for the user, exit 2."""


def pyplot():
    """matplotlib.pyplot on the Agg backend; without matplotlib, one line on
    stderr and exit 1 (the fix is a package, not the script)."""
    try:
        import matplotlib
    except ImportError:
        sys.stderr.write(f"{os.path.basename(sys.argv[0])}: matplotlib is not installed for "
                         f"{sys.executable} (Debian: apt install python3-matplotlib)\n")
        sys.exit(1)
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def number(text):
    """A table cell as a float: NaN for an empty or non-numeric cell."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def read_csv_rows(path, expected):
    """The rows of the CSV file `path` as dicts. BadInput "PATH: no such file;
    expected EXPECTED" when it is missing, "PATH: cannot read: WHY" when it
    cannot be read or decoded."""
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        raise BadInput(f"{path}: no such file; expected {expected}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise BadInput(f"{path}: cannot read: {e}") from None


def read_json(path, expected):
    """The JSON value in `path`, with read_csv_rows' errors (bad JSON: cannot read)."""
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise BadInput(f"{path}: no such file; expected {expected}") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise BadInput(f"{path}: cannot read: {e}") from None


def write_atomically(path, data):
    """`data` (str or bytes) into `path` by a temporary file beside it and a
    rename: a reader sees the old file or the new one, never part of one."""
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), prefix=".tmp-")
    with os.fdopen(fd, "wb" if isinstance(data, bytes) else "w") as f:
        f.write(data)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def save_png(fig, path, dpi=90):
    """A figure as a PNG, atomically, with no software tag (the same figure, the same bytes)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    write_atomically(path, buffer.getvalue())
