"""The derivation notebooks: the project's documentation, stored as jupytext percent-format files.

``01_one_arm.py`` .. ``05_c_code.py`` are notebooks; ``build.py`` executes them (``make docs``).
"""
