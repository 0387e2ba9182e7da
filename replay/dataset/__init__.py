"""Dataset publishing: the index, manifest rows, Croissant, datasheet."""
