"""zstd decompression for the trajectory reader, which numpy lacks: Debian's
python3-zstandard when it is installed, otherwise libzstd.so.1 itself through
ctypes (the C library every Debian system has, and the one the C++ build
links). Both check the frame's recorded size against the expected one, as
the C++ reader does."""

import ctypes
import ctypes.util

import numpy as np


class ZstdError(ValueError):
    """The zstd data cannot be decompressed to the size the chunk records."""


def _zstandard_decompress():
    import zstandard

    decompressor = zstandard.ZstdDecompressor()

    def decompress(data, raw_size):
        try:
            recorded = zstandard.frame_content_size(data)
        except zstandard.ZstdError as e:
            raise ZstdError(f"cannot decompress: {e}") from None
        if recorded != raw_size:
            raise ZstdError("compressed data does not match its recorded size")
        try:
            raw = decompressor.decompress(data, max_output_size=raw_size)
        except zstandard.ZstdError as e:
            raise ZstdError(f"cannot decompress: {e}") from None
        if len(raw) != raw_size:
            raise ZstdError("cannot decompress: short data")
        return raw

    return decompress


def _libzstd_decompress():
    name = ctypes.util.find_library("zstd") or "libzstd.so.1"
    lib = ctypes.CDLL(name)
    lib.ZSTD_getFrameContentSize.restype = ctypes.c_ulonglong
    lib.ZSTD_getFrameContentSize.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
    lib.ZSTD_decompress.restype = ctypes.c_size_t
    lib.ZSTD_decompress.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                                    ctypes.c_size_t]
    lib.ZSTD_isError.restype = ctypes.c_uint
    lib.ZSTD_isError.argtypes = [ctypes.c_size_t]
    lib.ZSTD_getErrorName.restype = ctypes.c_char_p
    lib.ZSTD_getErrorName.argtypes = [ctypes.c_size_t]

    def decompress(data, raw_size):
        # numpy arrays over the buffers: their addresses, without copying the data
        src = np.frombuffer(data, np.uint8)
        if lib.ZSTD_getFrameContentSize(src.ctypes.data, len(src)) != raw_size:
            raise ZstdError("compressed data does not match its recorded size")
        out = np.empty(raw_size, np.uint8)
        n = lib.ZSTD_decompress(out.ctypes.data, raw_size, src.ctypes.data, len(src))
        if lib.ZSTD_isError(n):
            raise ZstdError("cannot decompress: " + lib.ZSTD_getErrorName(n).decode())
        if n != raw_size:
            raise ZstdError("cannot decompress: short data")
        return out

    return decompress


def _default():
    try:
        return _zstandard_decompress(), "zstandard"
    except ImportError:
        pass
    try:
        return _libzstd_decompress(), "libzstd"
    except OSError:
        return None, None


decompress, backend = _default()
