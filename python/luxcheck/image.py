"""HDR image I/O (luxcheck::image): OpenEXR and Radiance .hdr read by content, OpenEXR written
atomically."""

from ._luxcheck import read_hdri, read_image, write_exr

__all__ = ["read_hdri", "read_image", "write_exr"]
