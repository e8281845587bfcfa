"""A plugin module whose import fails (tests/compile/test_user_target_models.py)."""

raise RuntimeError("the plugin's data file is missing\n(a second line the error must not show)")
