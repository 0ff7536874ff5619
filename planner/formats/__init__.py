"""Readers of the design formats: ``montage.design/1`` bundles, glTF/GLB and Rhino 3DM."""
