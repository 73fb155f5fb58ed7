"""foldopt: natural configurations of curved-crease folds.

The energy method of Badger, Nelson, Lang, Halverson & Howell,
"Normalized Coordinate Equations and an Energy Method for Predicting Natural
Curved-Fold Configurations", J. Appl. Mech. 86(7), 2019 (DOI 10.1115/1.4043285).

Pipeline, one module per concept::

    spec -> crease -> basis/fields -> domain -> energy -> optimize -> result -> store -> plots
"""

__version__ = "0.1.0"
