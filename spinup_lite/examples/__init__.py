"""Small stand-alone programs that the book builds step by step (not part of the training API)."""
