"""The hull: box statics and draught, Capytaine's BEM and its cache, the frequency-domain
hull of the thesis and the Cummins hull with its state-space radiation memory
(docs/theory/hull.md, docs/hull-bem.md).
"""
