"""The `nav` agent: a graph of the exploration and its metric map, one loop over small stages.

build.py makes it (features, closures, map, checked graph -> ``NavAgent``); agent.py is the
loop; goal.py, localise.py, drive.py, plan.py and stop.py are its stages; topo.py the graph,
posegraph.py the map, closures.py and neighbours.py the loop closures, scores.py what scores a
pair of views, cache.py the one cache, pose.py the pose algebra.
"""
