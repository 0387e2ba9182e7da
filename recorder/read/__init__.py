"""Reading recordings: opening, scanning, decoding, integrity checks."""
