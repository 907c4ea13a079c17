"""Goal finding: episodes, agents, trials and Table IV, plots, and the `nav` agent's graph stack."""
