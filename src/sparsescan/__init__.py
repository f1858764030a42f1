"""sparsescan: adaptive depth acquisition for scanning LiDAR.

>>> import sparsescan
>>> scene = sparsescan.load_scene()            # built-in synthetic scene
>>> acq = sparsescan.sample(scene, "knn", ratio=0.2, k=4, neighbourhood="square", alpha=0.5, rng=1)
>>> acq.ratio_achieved, acq.memory_bits(8)

The names below are loaded on first use (SPEC 1 lazy loading, with scientific Python's
``lazy_loader`` as scikit-image does): ``import sparsescan`` loads neither scipy nor any sampler
until one is asked for. ``__init__.pyi`` beside this file lists them, and is what type checkers and
editors read.
"""

import lazy_loader as _lazy_loader

__getattr__, __dir__, __all__ = _lazy_loader.attach_stub(__name__, __file__)
