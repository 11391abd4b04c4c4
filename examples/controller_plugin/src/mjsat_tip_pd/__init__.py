"""An example mjsat controller plug-in (see README.md)."""
