// Test cages made from the reference generator at test time (nothing generated is committed):
// a subset of a reference cage keeps some of its bars with their supplementary data (the
// installation order, grips, ties between kept bars and the tie instructions restricted to
// them), so the real planner plans it as it would plan those bars in the whole cage.
//
// Why a subset: no whole reference cage plans completely yet (helpers' STATUS.md, docs/
// decisions.md "What does not plan yet"), and approval needs a plan the verifier accepts. The
// subset's plan is made by the real planner in the real server; nothing is faked.

// Returns a copy of cage JSON `cage` (object) with only the bars whose id is in `keep`, named
// `name`. Bar ids are kept as they are.
export function subsetCage(cage, keep, name) {
  const ids = new Set(keep);
  const out = structuredClone(cage);
  out.name = name;
  out.source = `${cage.source ?? cage.name}, bars ${[...ids].join(',')}`;
  out.bars = cage.bars.filter((b) => ids.has(b.id));
  const s = cage.supplementary;
  if (s) {
    const ties = s.ties.filter((t) => ids.has(t.bar_a) && ids.has(t.bar_b));
    const tieIds = new Set(ties.map((t) => t.id));
    out.supplementary = {
      installation_order: s.installation_order.filter((b) => ids.has(b)),
      grips: s.grips.filter((g) => ids.has(g.bar)),
      ties,
      tie_instructions: s.tie_instructions.filter((x) => ids.has(x.bar)).map((x) => {
        const order = x.tie_order.filter((t) => tieIds.has(t));
        // A release before a tie that is gone moves to the next kept tie of the bar.
        const releases = [];
        for (const r of x.releases || []) {
          const later = x.tie_order.slice(x.tie_order.indexOf(r.before_tie)).filter((t) => tieIds.has(t));
          if (later.length) releases.push({ ...r, before_tie: later[0] });
        }
        return { ...x, tie_order: order, releases };
      }),
    };
  }
  return out;
}

// Ids of the bars with these marks.
export function idsOf(cage, marks) {
  return marks.map((m) => {
    const b = cage.bars.find((x) => x.mark === m);
    if (!b) throw new Error(`no bar ${m} in ${cage.name}`);
    return b.id;
  });
}
