"""Tools for seeing what a broken training run looks like (the book's debugging atlas)."""
