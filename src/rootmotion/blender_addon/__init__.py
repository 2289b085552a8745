"""The Blender extension: ``extension.py`` is the add-on (it runs inside Blender, as the
zip's ``__init__.py``), ``build.py`` the command that builds its zip."""
