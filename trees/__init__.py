"""Soma BT trees: the behavior-tree engine (`trees.engine`), YAML missions, the runner and the `soma` CLI."""
