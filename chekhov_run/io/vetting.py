"""Vetting an untrusted HDF5 file before h5py reads it: nothing outside it, nothing huge.

An artifact is input like any other: a file from a colleague, a CI cache, a download.
HDF5 can make a read leave the file (external links, external raw storage, virtual
datasets that map other files) and can declare a dataset of terabytes in a few hundred
bytes (chunked, never written, filled on read), and can name a filter that HDF5 looks
for as a plugin library. :func:`vet_file` walks the file's metadata — links, storage
properties, filters, shapes and types, never the data — and refuses all of that, so that
the reader only then reads what it checked.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout

if TYPE_CHECKING:
    import h5py

#: Largest dataset or attribute read [bytes]: the ten-step walk's biggest is ~5 MB.
MAX_DATASET_BYTES = 256 * 2**20
#: Most objects (groups, datasets) a plan file may hold: two per activity and a few more.
MAX_OBJECTS = 100_000
#: Deepest group nesting of the layout (``activities/0000/tubes``), with room to spare.
MAX_DEPTH = 8
#: Element kinds a plan file stores: floats, integers, booleans, text.
_KINDS = frozenset("fiubSO")


def _check_type(path: object, name: str, dtype: np.dtype, shape: tuple[int, ...]) -> None:
    import h5py

    if dtype.fields is not None or dtype.subdtype is not None or dtype.kind not in _KINDS:
        raise ArtifactError(f"{path}: damaged plan file: {name} has an unexpected type {dtype}")
    if dtype.kind == "O" and h5py.check_string_dtype(dtype) is None:
        raise ArtifactError(f"{path}: damaged plan file: {name} has an unexpected type {dtype}")
    size = int(np.prod(shape, dtype=np.float64)) * max(dtype.itemsize, 1)
    if size > MAX_DATASET_BYTES:
        raise ArtifactError(
            f"{path}: damaged plan file: {name} declares shape {shape}, "
            f"{size / 2**20:.0f} MiB, more than the {MAX_DATASET_BYTES // 2**20} MiB a plan "
            "file may hold (MAX_DATASET_BYTES)"
        )


def _check_attributes(path: object, obj: h5py.HLObject) -> None:
    for key in obj.attrs:
        attribute = obj.attrs.get_id(key)
        shape = attribute.shape if attribute.shape is not None else ()
        _check_type(path, f"attribute {obj.name}@{key}", attribute.dtype, shape)


def filter_names(plist: h5py.h5p.PropDCID) -> list[str]:
    """Return the names (``layout.FILTER_*``) of a dataset's filters; ``?<id>`` if unknown."""
    import h5py

    known = {
        h5py.h5z.FILTER_DEFLATE: layout.FILTER_DEFLATE,
        h5py.h5z.FILTER_SHUFFLE: layout.FILTER_SHUFFLE,
        h5py.h5z.FILTER_FLETCHER32: layout.FILTER_FLETCHER32,
    }
    codes = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
    return [known.get(code, f"?{code}") for code in codes]


def _check_dataset(path: object, dataset: h5py.Dataset) -> None:
    name = dataset.name
    if dataset.is_virtual:
        raise ArtifactError(f"{path}: refused: {name} is a virtual dataset (maps other files)")
    plist = dataset.id.get_create_plist()
    if plist.get_external_count() > 0:
        raise ArtifactError(f"{path}: refused: {name} stores its data in external files")
    shape = dataset.shape if dataset.shape is not None else ()
    _check_type(path, name, dataset.dtype, shape)
    unknown = [f for f in filter_names(plist) if f.startswith("?")]
    if unknown:
        raise ArtifactError(
            f"{path}: refused: {name} uses HDF5 filter {unknown[0][1:]}; a plan file uses "
            f"only {layout.FILTER_FLETCHER32}, {layout.FILTER_SHUFFLE} and "
            f"{layout.FILTER_DEFLATE}"
        )


def vet_file(path: object, f: h5py.File) -> None:
    """Refuse a file that reaches outside itself, or declares more data than a plan holds.

    Only the metadata is read: links, creation properties, shapes and types.

    Args:
        path: the file's path, for messages.
        f: the open file.

    Raises:
        ArtifactError: a soft or external link (the writer makes neither), a virtual
            dataset or external storage, a filter other than fletcher32, shuffle and
            deflate, an object that is neither group nor dataset,
            nesting deeper than ``MAX_DEPTH``, more than ``MAX_OBJECTS`` objects, a
            compound or reference type, or a dataset or attribute over
            ``MAX_DATASET_BYTES``.
    """
    import h5py

    count = 0
    stack: list[tuple[h5py.Group, int]] = [(f, 0)]
    _check_attributes(path, f)
    while stack:
        group, depth = stack.pop()
        for key in group:
            count += 1
            if count > MAX_OBJECTS:
                raise ArtifactError(
                    f"{path}: refused: more than {MAX_OBJECTS} objects (MAX_OBJECTS)"
                )
            link = group.get(key, getlink=True)
            where = f"{group.name.rstrip('/')}/{key}"
            if isinstance(link, h5py.ExternalLink):
                raise ArtifactError(
                    f"{path}: refused: {where} is an external link to {link.filename}"
                )
            if not isinstance(link, h5py.HardLink):
                raise ArtifactError(f"{path}: refused: {where} is a soft link, not data")
            obj = group[key]
            _check_attributes(path, obj)
            if isinstance(obj, h5py.Dataset):
                _check_dataset(path, obj)
            elif isinstance(obj, h5py.Group):
                if depth + 1 >= MAX_DEPTH:
                    raise ArtifactError(f"{path}: refused: groups nested deeper than {MAX_DEPTH}")
                stack.append((obj, depth + 1))
            else:
                raise ArtifactError(f"{path}: refused: {where} is neither a group nor a dataset")
