"""``foldopt.h5format.dataset`` and ``member``: the checked reads both file readers use,
against h5py's own high-level reading of the same file (the reference)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from foldopt import h5format


@pytest.fixture()
def sample(tmp_path):
    """One file with every kind of object a damaged or hostile file could hold where a
    foldopt reader expects numbers."""
    path = tmp_path / "sample.h5"
    (tmp_path / "raw.bin").write_bytes(np.arange(4, dtype="<f8").tobytes())
    with h5py.File(path, "w") as f:
        g = f.create_group("fields")
        g["s"] = np.linspace(0.0, 1.0, 7)
        g["big_endian"] = np.arange(5, dtype=">f8") / 3
        g["ints"] = np.arange(12, dtype="<i4").reshape(3, 4)
        g["scalar"] = 2.5
        g["empty"] = np.zeros((0, 3))
        g["null"] = h5py.Empty("f8")
        g["text"] = "a label"
        g["bools"] = np.array([True, False])
        g.create_dataset("outside", shape=(4,), dtype="<f8",
                         external=[(str(tmp_path / "raw.bin"), 0, 32)])
        g["source"] = np.arange(3.0)
        layout = h5py.VirtualLayout(shape=(3,), dtype="f8")
        layout[:] = h5py.VirtualSource(".", "fields/source", shape=(3,))  # this file
        g.create_virtual_dataset("virtual", layout, fillvalue=0.0)
        g.create_dataset("huge", shape=(20_000_000,), dtype="f8")  # never written: no bytes
        g.create_group("a_group")
        g["soft"] = h5py.SoftLink("/fields/s")
        g["elsewhere"] = h5py.ExternalLink("other.h5", "/x")
    return path


@pytest.mark.parametrize("name", ["s", "big_endian", "ints", "scalar", "empty"])
def test_numbers_read_as_h5py_reads_them(sample, name):
    with h5py.File(sample, "r") as f:
        got = h5format.dataset(f, f"fields/{name}", ndim=None)
        expected = f[f"fields/{name}"][()]
    assert type(got) is type(expected)
    assert np.asarray(got).dtype == np.asarray(expected).dtype
    assert np.shape(got) == np.shape(expected)
    assert np.array_equal(got, expected)


def test_text_read_as_str(sample):
    with h5py.File(sample, "r") as f:
        assert h5format.dataset(f, "fields/text", kinds="text") == "a label"
        with pytest.raises(TypeError, match=r"fields/s holds float64 data, not text"):
            h5format.dataset(f, "fields/s", kinds="text")


#: (path, error, message, whether the problem lies before the path's last name)
REFUSALS = [
    ("fields/outside", ValueError, r"fields/outside is stored outside the file", False),
    ("fields/virtual", ValueError, r"fields/virtual is stored outside the file", False),
    ("fields/huge", ValueError, r"fields/huge declares 20000000 elements, more than a "
                                r"foldopt file holds \(10000000\)", False),
    ("fields/null", ValueError, r"fields/null declares None elements", False),
    ("fields/text", TypeError, r"fields/text holds object data, not numbers", False),
    ("fields/bools", TypeError, r"fields/bools holds bool data, not numbers", False),
    ("fields/a_group", TypeError, r"fields/a_group is a Group, not a dataset", False),
    ("fields/soft", ValueError, r"fields/soft is a link \(soft\); a foldopt file holds", False),
    ("fields/elsewhere", ValueError, r"fields/elsewhere is a link to another file", False),
    ("fields/missing", KeyError, r"fields/missing is missing", False),
    # on the way: a missing group, a link, a dataset where a group should be, no name
    ("nothing/s", KeyError, r"nothing/s is missing", True),
    ("fields/soft/x", ValueError, r"fields/soft/x is a link \(soft\)", True),
    ("fields/elsewhere/x", ValueError, r"fields/elsewhere/x is a link to another file", True),
    ("fields/s/x", TypeError, r"fields/s/x: 'x' is inside a Dataset, not a group", True),
    ("fields/ints/x/y", TypeError, r"fields/ints/x/y: 'x' is inside a Dataset, not a group",
     True),
    ("fields//s", KeyError, r"fields//s is missing", True),
    ("/fields/s", KeyError, r"/fields/s is missing", True),
    ("fields/", KeyError, r"fields/ is missing", True),
    ("", KeyError, r" is missing", True),
]


@pytest.mark.parametrize(("path", "error", "message", "on_the_way"), REFUSALS)
def test_refused_before_read(sample, path, error, message, on_the_way):
    """Refused before anything is read, the message naming the whole path; a problem on
    the way to the dataset as :func:`h5format.member` refuses it."""
    with h5py.File(sample, "r") as f:
        with pytest.raises(error, match=message):
            h5format.dataset(f, path)
        if on_the_way:
            with pytest.raises(error, match=message):
                h5format.member(f, path)


def test_shape_checks(sample):
    with h5py.File(sample, "r") as f:
        assert h5format.dataset(f, "fields/ints", shape=(3, 4)).shape == (3, 4)
        with pytest.raises(ValueError, match=r"fields/ints has shape \(3, 4\), expected "
                                             r"\(4, 3\)"):
            h5format.dataset(f, "fields/ints", shape=(4, 3))
        with pytest.raises(ValueError, match=r"expected a 1-D array"):
            h5format.dataset(f, "fields/ints", ndim=1)
        assert h5format.dataset(f, "fields/s", kinds="f", ndim=1).shape == (7,)
        with pytest.raises(TypeError, match=r"fields/ints holds int32 data, not numbers"):
            h5format.dataset(f, "fields/ints", kinds="f")


def test_member_and_has_follow_hard_links_only(sample):
    with h5py.File(sample, "r") as f:
        assert h5format.member(f, "fields/s").shape == (7,)
        assert h5format.has(f, "fields/s") and not h5format.has(f, "fields/nothing")
        assert not h5format.has(f, "fields/s/deeper")  # inside a dataset: no such path
        assert not h5format.has(f, "") and not h5format.has(f, "fields//s")
        with pytest.raises(ValueError, match=r"fields/soft is a link \(soft\)"):
            h5format.has(f, "fields/soft")
        with pytest.raises(KeyError, match=r"nothing/s is missing"):
            h5format.member(f, "nothing/s")
