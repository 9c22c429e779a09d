"""Figure scripts: each ``figures/fig*.py`` is runnable alone and exposes ``main()``."""
