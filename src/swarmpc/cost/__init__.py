"""The local problem's cost: named terms (numpy reference), the compiled kernel and the symbolic
CasADi cost.
"""
