"""Post-processing: the thesis figures (neptunus), the metrics of summary.json, the 3D
animation and the ParaView export.
"""
