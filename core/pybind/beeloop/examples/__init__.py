"""Plugins written in Python that ship with beeloop, to fly and to start from
(docs/python.md, "Plugins in Python"): `hover_law.HoverLaw`, the paper's hover
law, and `image_interpolation.ImageInterpolation`, Srinivasan's flow."""
