"""The genealogy that a trajectory's breakage events record: who split into
whom, when, under what stress. The same answers as `crumble replay FILE
lineage` (apps/replay_lineage.cpp)."""

import numpy as np

# BreakageCriterion codes in an event record (engine/breakage_event.hpp).
CRITERIA = ("octahedral_shear", "max_contact_force")


class Lineage:
    """Built from a trajectory's events (Trajectory.lineage). Ids are ints;
    an id that never broke has no children, an original grain has parent -1."""

    def __init__(self, events, first_ids=np.zeros(0, np.int64),
                 first_generations=np.zeros(0, np.int64)):
        self.events = events
        self._split = {int(p): i for i, p in enumerate(events["parent"])}
        self._parent = {}
        for e in events:
            self._parent[int(e["child_a"])] = int(e["parent"])
            self._parent[int(e["child_b"])] = int(e["parent"])
        self._first_ids = np.asarray(first_ids, np.int64)
        # The original grains: generation 0 in the first frame.
        self.grains = int(np.count_nonzero(np.asarray(first_generations) == 0))
        children = np.concatenate((events["child_a"], events["child_b"])).astype(np.int64)
        order = np.argsort(children, kind="stable")
        self._children_sorted = children[order]
        self._parents_sorted = np.concatenate((events["parent"], events["parent"]))[order]

    def parent_of(self, particle_id):
        """The id it split from, or -1 for an original grain."""
        return self._parent.get(int(particle_id), -1)

    def children_of(self, particle_id):
        """The two ids it split into, or None if it never broke."""
        i = self._split.get(int(particle_id))
        return None if i is None else (int(self.events["child_a"][i]),
                                       int(self.events["child_b"][i]))

    def breakage_of(self, particle_id):
        """Its breakage event (a record of Trajectory.events), or None."""
        i = self._split.get(int(particle_id))
        return None if i is None else self.events[i]

    def generation_of(self, particle_id):
        p = self._parent.get(int(particle_id))
        return 0 if p is None else int(self.events["generation"][self._split[p]])

    def grain_of(self, ids):
        """The original grain each id descends from (itself for an original):
        an int for an int, an int64 array for an array."""
        scalar = np.ndim(ids) == 0
        g = np.array(ids, dtype=np.int64, ndmin=1)
        while len(self._children_sorted):
            pos = np.minimum(np.searchsorted(self._children_sorted, g),
                             len(self._children_sorted) - 1)
            hit = self._children_sorted[pos] == g
            if not hit.any():
                break
            g[hit] = self._parents_sorted[pos[hit]]
        return int(g[0]) if scalar else g

    def _count(self, particle_id, generation):
        """(fragments alive at the end below it, breakages, deepest generation)."""
        leaves = breakages = 0
        deepest = generation
        stack = [(int(particle_id), generation)]
        while stack:
            i, gen = stack.pop()
            deepest = max(deepest, gen)
            children = self.children_of(i)
            if children is None:
                leaves += 1
                continue
            breakages += 1
            stack += [(c, gen + 1) for c in children]
        return leaves, breakages, deepest

    def fragments_of(self, particle_id):
        """The ids of the fragments it ended as (itself if it never broke), sorted."""
        out, stack = [], [int(particle_id)]
        while stack:
            i = stack.pop()
            children = self.children_of(i)
            if children is None:
                out.append(i)
            else:
                stack += children
        return np.sort(np.array(out, dtype=np.int64))

    def tree(self, particle_id, generation=None):
        """Its breakage tree as nested dicts: id, generation, and for one that
        broke broke_at, criterion, measure, strength, position and its two children's trees."""
        particle_id = int(particle_id)
        if generation is None:
            generation = self.generation_of(particle_id)
        node = {"id": particle_id, "generation": generation}
        e = self.breakage_of(particle_id)
        if e is not None:
            node.update({"broke_at": float(e["time"]),
                         "criterion": CRITERIA[int(e["criterion"])],
                         "measure": float(e["measure"]),
                         "strength": float(e["strength"]),
                         "position": [float(e["x"]), float(e["y"]), float(e["z"])],
                         "children": [self.tree(e["child_a"], int(e["generation"])),
                                      self.tree(e["child_b"], int(e["generation"]))]})
        return node

    def describe(self, particle_id):
        """What `crumble replay FILE lineage --grain ID` prints, as a dict."""
        particle_id = int(particle_id)
        known = particle_id in self._split or particle_id in self._parent or (
            np.any(self._first_ids == particle_id))
        if not known:
            raise KeyError(f"particle {particle_id} is not in the trajectory")
        generation = self.generation_of(particle_id)
        leaves, breakages, deepest = self._count(particle_id, generation)
        return {"grain": self.grain_of(particle_id), "root": particle_id,
                "breakages": breakages, "fragments": leaves, "generations": deepest,
                "tree": self.tree(particle_id, generation)}

    def summary(self):
        """What `crumble replay FILE lineage` prints, as a dict."""
        by_generation, grains = {}, {}
        for e in self.events:
            gen = int(e["generation"])
            by_generation[gen] = by_generation.get(gen, 0) + 1
            grain = self.grain_of(int(e["parent"]))
            if grain not in grains:
                leaves, breakages, deepest = self._count(grain, 0)
                grains[grain] = {"grain": grain, "breakages": breakages, "fragments": leaves,
                                 "generations": deepest}
        return {"grains": self.grains, "grains_broken": len(grains),
                "breakages": len(self.events),
                "generations": max(by_generation, default=0),
                "by_generation": [{"generation": g, "fragments_made": 2 * n}
                                  for g, n in sorted(by_generation.items())],
                "broken_grains": [grains[g] for g in sorted(grains)]}
