"""The multi-object RGB-D grasp dataset (thesis 4.6.1): format, loader, augmentation, importers."""
