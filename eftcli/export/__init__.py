"""Hand-off to the real-time DSP (Appendix 6): the ``eft_nonlinear.h`` header and a
portable C99 compensator.  The C sources are templates in ``templates/``."""
