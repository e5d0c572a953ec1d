"""The controller: the Matsuoka CPG network of Eqs. 1-9 (`cpg`), its parameter sets and files
(`params`, with the paper's Table 1 sets in `data/`), and scripted gaits for tests (`scripted`).
"""
