"""Mission files shipped with Soma BT (YAML); a package so that wheels carry them."""
