"""hw2lib: the library behind the AA274 Problem Set 2 (Perception) workbook.

One module per concern; data flows one way: generators/loaders -> algorithms -> plots, CLI, notebooks.
"""

__version__ = "0.1.0"
