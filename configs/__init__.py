"""The example configs, installed as package data of ``groovewear.configs``.

``groovewear init [DIR]`` writes them to DIR/configs/; this file makes the folder a package so
that ``importlib.resources.files("groovewear.configs")`` finds them in editable installs too.
"""
