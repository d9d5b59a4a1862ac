/*
 * same_commands.c: whether two command files (`tick,actuator_force_n`
 * columns, any others ignored) hold the same commands, bit for bit: the
 * same ticks, each force parsed as a double with the same bits (or both
 * empty: unanswered).
 *
 *   same_commands EXPECTED.csv GOT.csv
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_COLUMNS = 64 };

struct table {
    FILE *file;
    const char *path;
    int tick, force;
    char *line;
    size_t room;
    long line_number;
};

/* Field `i` of `line` (split at commas in place). */
static char *field(char *line, int i) {
    char *p = line;
    for (int k = 0; k < i; ++k) {
        p = strchr(p, ',');
        if (!p) return NULL;
        ++p;
    }
    p[strcspn(p, ",\r\n")] = '\0';
    return p;
}

static int open_table(struct table *t, const char *path) {
    t->path = path;
    t->line = NULL;
    t->room = 0;
    t->line_number = 1;
    t->file = fopen(path, "r");
    if (!t->file || getline(&t->line, &t->room, t->file) < 0) {
        fprintf(stderr, "same_commands: cannot read %s\n", path);
        return -1;
    }
    t->tick = t->force = -1;
    char *copy = strdup(t->line);
    for (int i = 0; i < MAX_COLUMNS; ++i) {
        strcpy(copy, t->line);
        char *name = field(copy, i);
        if (!name) break;
        if (strcmp(name, "tick") == 0) t->tick = i;
        if (strcmp(name, "actuator_force_n") == 0) t->force = i;
    }
    free(copy);
    if (t->tick < 0 || t->force < 0) {
        fprintf(stderr, "same_commands: %s has no tick,actuator_force_n columns\n", path);
        return -1;
    }
    return 0;
}

/* The next row's tick and force text; 0 at the end. */
static int next(struct table *t, char *tick, char *force, size_t room) {
    if (getline(&t->line, &t->room, t->file) < 0) return 0;
    ++t->line_number;
    char *copy = strdup(t->line);
    char *a = field(copy, t->tick);
    snprintf(tick, room, "%s", a ? a : "?");
    strcpy(copy, t->line);
    char *b = field(copy, t->force);
    snprintf(force, room, "%s", b ? b : "?");
    free(copy);
    return 1;
}

static int same_force(const char *a, const char *b) {
    if (*a == '\0' || *b == '\0') return *a == '\0' && *b == '\0';
    char *ea, *eb;
    double x = strtod(a, &ea), y = strtod(b, &eb);
    return *ea == '\0' && *eb == '\0' && memcmp(&x, &y, sizeof x) == 0;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: same_commands EXPECTED.csv GOT.csv\n");
        return 2;
    }
    struct table e, g;
    if (open_table(&e, argv[1]) || open_table(&g, argv[2])) return 2;
    char et[64], ef[64], gt[64], gf[64];
    long rows = 0, answered = 0;
    for (;;) {
        int more_e = next(&e, et, ef, sizeof et), more_g = next(&g, gt, gf, sizeof gt);
        if (!more_e && !more_g) break;
        if (more_e != more_g) {
            fprintf(stderr, "same_commands: %s has %s rows than %s (%ld in common)\n", argv[2],
                    more_e ? "fewer" : "more", argv[1], rows);
            return 1;
        }
        if (strcmp(et, gt) != 0 || !same_force(ef, gf)) {
            fprintf(stderr, "same_commands: row %ld: %s says tick %s force `%s`, %s says tick %s force `%s`\n",
                    rows + 1, argv[1], et, ef, argv[2], gt, gf);
            return 1;
        }
        ++rows;
        answered += *ef != '\0';
    }
    printf("same_commands: %ld ticks (%ld answered) identical in %s and %s\n", rows, answered, argv[1], argv[2]);
    return rows > 0 && answered > 0 ? 0 : 1;
}
