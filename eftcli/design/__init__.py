"""Design calculations of the Appendix 3 procedure: compensation constants, stability
(maximum controller P gain), flow-identification test planning and the capacity check.

Submodules are imported on use (``from eftcli.design.stability import max_p_gain``) so
that importing this package stays light.
"""
