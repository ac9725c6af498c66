"""Strings as the C++ writer (util/h5.cpp write_strings) stores them, for the converters."""
import numpy as np


def fixed_strings(values):
    """Values as fixed-length, null-padded UTF-8 (no HDF5 global heap): (array, h5py dtype)."""
    import h5py  # the converters report a missing h5py as one line before they get here

    encoded = [str(v).encode("utf-8") for v in values]
    width = max([1] + [len(e) for e in encoded])
    text = h5py.string_dtype("utf-8", width)
    return np.array(encoded, dtype=text), text
