/* Stacks of right halves still to search, one stack per lane: an interval's coefficients, its
 * position and its level. A lane indexes its stack by its own count, so a push or a pop copies lane by
 * lane, from the lane's vector into the stack's scalars of that lane and back (lanes.cl's LANE and
 * SET_LANE). Written once for the coefficient and position types, vector and scalar, and the depth:
 * LongStack (descartes-fixed's 64-bit integers), MAXDEPTH deep; mixed.cl's PieceStack. (The bernstein
 * and descartes isolators walk one tree a packet and keep one pending half for all lanes at once.)
 *
 * STACK_PATH 1 is a device's choice for private memory that is registers (GPUs): the bernstein and
 * descartes isolators then keep only each pending interval's position, width and level, about
 * MAXDEPTH x 20 bytes a packet in double instead of MAXDEPTH x (DEG + 1) x 8 a lane (28 KB at degree
 * 16 and 4 lanes), and the first interval's coefficients, and rebuild a popped interval's
 * coefficients from those by the same bisections that reached it (its `replay`, below), operation
 * for operation, so both give the same answers bit for bit, at up to MAXDEPTH bisections a pop. */
#define LANE_STACK(Stack, C, P, C_LANE, P_LANE, LANE_C, LANE_P, SET_LANE_C, SET_LANE_P, DEPTH)          \
typedef struct {                                                                                    \
    C_LANE c[DEPTH][MAXDEG + 1][LANES];                                                             \
    P_LANE pos[DEPTH][LANES];                                                                       \
    int level[DEPTH][LANES];                                                                        \
} Stack;                                                                                            \
                                                                                                    \
/* In the lanes of m: c[0..degree], pos and level onto the lane's stack, whose top grows by one. */\
void push_##Stack(Stack *s, maskW m, intW *top, const C *c, int degree, P pos, intW level)         \
{                                                                                                   \
    UNROLL for (int i = 0; i < LANES; ++i) {                                                        \
        if (!LANE_INT(m, i)) continue;                                                              \
        const int t = LANE_INT(*top, i);                                                            \
        for (int k = 0; k <= degree; ++k) s->c[t][k][i] = LANE_C(c[k], i);                         \
        s->pos[t][i] = LANE_P(pos, i);                                                              \
        s->level[t][i] = LANE_INT(level, i);                                                        \
    }                                                                                               \
    *top = SELECT(*top, *top + 1, m);                                                               \
}                                                                                                   \
                                                                                                    \
/* Where the active lanes of `done` have searched their interval: the next right half off the      \
 * lane's stack into c, pos and level, or, on an empty stack, the end of that lane's search.       \
 * Returns the lanes still searching. */                                                            \
maskW next_from_##Stack(Stack *s, maskW active, maskW done, intW *top, C *c, int degree, P *pos,   \
                        intW *level)                                                                \
{                                                                                                   \
    const maskW pop = active && done && *top > 0;                                                   \
    if (ANY(pop)) {                                                                                 \
        *top = SELECT(*top, *top - 1, pop);                                                         \
        UNROLL for (int i = 0; i < LANES; ++i) {                                                    \
            if (!LANE_INT(pop, i)) continue;                                                        \
            const int t = LANE_INT(*top, i);                                                        \
            for (int k = 0; k <= degree; ++k) SET_LANE_C(c[k], i, s->c[t][k][i]);                  \
            SET_LANE_P(*pos, i, s->pos[t][i]);                                                      \
            SET_LANE_INT(*level, i, s->level[t][i]);                                                \
        }                                                                                           \
    }                                                                                               \
    return active && !(done && !pop);                                                               \
}
#ifndef STACK_PATH
#define STACK_PATH 0
#endif
LANE_STACK(LongStack, longW, ulongW, long, ulong, LANE_LONG, LANE_ULONG, SET_LANE_LONG, SET_LANE_ULONG, MAXDEPTH)

/* The `replay` of an isolator that bisects with its own SOLVER_FN(halves) and keeps positions only
 * (STACK_PATH): in the lanes of m, its coefficients on [lo, lo + 2^-level] rebuilt from those on the
 * whole interval (`first`) by the level bisections that reach it, the search's own (lo is a multiple
 * of 2^-level, so each comparison with a midpoint is exact). A solver file defines it with
 * DEFINE_REPLAY after its halves. */
#define DEFINE_REPLAY                                                                               \
void SOLVER_FN(replay)(const realW *first, realW *b, realW lo, intW level, maskW m)                \
{                                                                                                   \
    if (!ANY(m)) return;                                                                            \
    realW cur[DEG + 1], start = 0;                                                                  \
    UNROLL for (int k = 0; k <= DEG; ++k) cur[k] = first[k];                                        \
    for (int l = 0; l < MAXDEPTH; ++l) {                                                            \
        const maskW step = m && level > l;                                                          \
        if (!ANY(step)) break;                                                                      \
        realW left[DEG + 1], right[DEG + 1];                                                        \
        SOLVER_FN(halves)(cur, left, right);                                                        \
        const realW middle = start + half_power((intW)(l + 1));                                     \
        const maskW to_right = step && lo >= middle, to_left = step && !to_right;                   \
        UNROLL for (int k = 0; k <= DEG; ++k)                                                       \
            cur[k] = SELECT(SELECT(cur[k], left[k], to_left), right[k], to_right);                  \
        start = SELECT(start, middle, to_right);                                                    \
    }                                                                                               \
    UNROLL for (int k = 0; k <= DEG; ++k) b[k] = SELECT(b[k], cur[k], m);                           \
}
