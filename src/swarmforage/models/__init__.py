"""Noise models: sound (``comm``) and the object detector (``vision``)."""
