//! LDR frames (JPEG/PNG/TIFF): linearisation by the sRGB curve, a gamma, or an hdrgen `.rsp` response.
