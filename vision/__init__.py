"""vision: RGB-D sources, the segment-track-mask pipeline, image preprocessing and ResNet features.

A plain library: it never imports zenoh or the other apprentice packages.
"""
