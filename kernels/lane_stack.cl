/* The isolators' stacks of right halves still to search, one stack per lane: an interval's
 * coefficients, its position and its level. A lane indexes its stack by its own count, so a push
 * or a pop copies lane by lane, from the lane's vector into the stack's scalars of that lane and back
 * (lanes.cl's LANE and SET_LANE). Written once for the coefficient and position types, vector and
 * scalar, and the depth:
 * RealStack (descartes, bernstein) and LongStack (descartes-fixed's 64-bit integers), MAXDEPTH
 * deep; mixed.cl's PieceStack.
 *
 * With STACK_PATH 1, RealStack keeps only each interval's position and level (LANE_PATH_STACK):
 * about (MAXDEPTH x 12 + MAXDEG x 8) bytes a lane in double instead of MAXDEPTH x (MAXDEG + 1) x 8
 * (28 KB at degree 16 and 4 lanes), for devices whose private memory is registers (GPUs). The
 * isolator then rebuilds a popped interval's coefficients from its first interval's by the same
 * bisections that reached it (its `replay`), operation for operation, so both stacks give the
 * same answers bit for bit, at up to MAXDEPTH bisections a pop. */
#define LANE_STACK(Stack, C, P, C_LANE, P_LANE, LANE_C, LANE_P, SET_LANE_C, SET_LANE_P, DEPTH)    \
typedef struct {                                                                                    \
    C_LANE c[DEPTH][MAXDEG + 1][LANES];                                                             \
    P_LANE pos[DEPTH][LANES];                                                                       \
    int level[DEPTH][LANES];                                                                        \
} Stack;                                                                                            \
                                                                                                    \
/* In the lanes of m: c[0..degree], pos and level onto the lane's stack, whose top grows by one. */ \
void push_##Stack(Stack *s, maskW m, intW *top, const C *c, int degree, P pos, intW level)         \
{                                                                                                   \
    UNROLL for (int i = 0; i < LANES; ++i) {                                                        \
        if (!LANE_INT(m, i)) continue;                                                              \
        const int t = LANE_INT(*top, i);                                                            \
        for (int k = 0; k <= degree; ++k) s->c[t][k][i] = LANE_C(c[k], i);                          \
        s->pos[t][i] = LANE_P(pos, i);                                                              \
        s->level[t][i] = LANE_INT(level, i);                                                        \
    }                                                                                               \
    *top = SELECT(*top, *top + 1, m);                                                               \
}                                                                                                   \
                                                                                                    \
/* Where the active lanes of `done` have searched their interval: the next right half off the      \
 * lane's stack into c, pos and level, or, on an empty stack, the end of that lane's search.        \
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
            for (int k = 0; k <= degree; ++k) SET_LANE_C(c[k], i, s->c[t][k][i]);                   \
            SET_LANE_P(*pos, i, s->pos[t][i]);                                                      \
            SET_LANE_INT(*level, i, s->level[t][i]);                                                \
        }                                                                                           \
    }                                                                                               \
    return active && !(done && !pop);                                                               \
}
/* A stack of positions and levels only, with LANE_STACK's calls: the coefficients a push is given
 * are not kept and a pop leaves c as it is (the caller rebuilds them). */
#define LANE_PATH_STACK(Stack, C, P, P_LANE, LANE_P, SET_LANE_P, DEPTH)                             \
typedef struct {                                                                                    \
    P_LANE pos[DEPTH][LANES];                                                                       \
    int level[DEPTH][LANES];                                                                        \
} Stack;                                                                                            \
                                                                                                    \
void push_##Stack(Stack *s, maskW m, intW *top, const C *c, int degree, P pos, intW level)         \
{                                                                                                   \
    UNROLL for (int i = 0; i < LANES; ++i) {                                                        \
        if (!LANE_INT(m, i)) continue;                                                              \
        const int t = LANE_INT(*top, i);                                                            \
        s->pos[t][i] = LANE_P(pos, i);                                                              \
        s->level[t][i] = LANE_INT(level, i);                                                        \
    }                                                                                               \
    *top = SELECT(*top, *top + 1, m);                                                               \
}                                                                                                   \
                                                                                                    \
maskW next_from_##Stack(Stack *s, maskW active, maskW done, intW *top, C *c, int degree, P *pos,   \
                        intW *level)                                                                \
{                                                                                                   \
    const maskW pop = active && done && *top > 0;                                                   \
    if (ANY(pop)) {                                                                                 \
        *top = SELECT(*top, *top - 1, pop);                                                         \
        UNROLL for (int i = 0; i < LANES; ++i) {                                                    \
            if (!LANE_INT(pop, i)) continue;                                                        \
            const int t = LANE_INT(*top, i);                                                        \
            SET_LANE_P(*pos, i, s->pos[t][i]);                                                      \
            SET_LANE_INT(*level, i, s->level[t][i]);                                                \
        }                                                                                           \
    }                                                                                               \
    return active && !(done && !pop);                                                               \
}

#ifndef STACK_PATH
#define STACK_PATH 0
#endif
#if STACK_PATH
LANE_PATH_STACK(RealStack, realW, realW, real, LANE, SET_LANE, MAXDEPTH)
#else
LANE_STACK(RealStack, realW, realW, real, real, LANE, LANE, SET_LANE, SET_LANE, MAXDEPTH)
#endif
LANE_STACK(LongStack, longW, ulongW, long, ulong, LANE_LONG, LANE_ULONG, SET_LANE_LONG, SET_LANE_ULONG, MAXDEPTH)
