"""Problem 3: HOG + linear SVM pedestrian detection (data.py: the rendered dataset and its loaders)."""
