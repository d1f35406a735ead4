"""The compiled kernels' machinery: the kernel decorator, its on-disk cache and the warm-up."""
