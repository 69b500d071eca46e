//! (stage `synth`: see the design doc; filled in by its issue.)
