"""Code generation: sympy expressions printed as C, rendered through the jinja2 templates, compiled with cffi into a verified cache."""
