"""The models as physics in sympy: the Model class, labelled matrices and linearisation, the thesis's vehicle and its variants, and the registry of models to generate."""
