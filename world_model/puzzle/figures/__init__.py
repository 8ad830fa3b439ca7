"""Named Soma figures shipped as YAML data (a package only so that the wheel carries them)."""
