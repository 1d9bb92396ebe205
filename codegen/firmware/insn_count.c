/* insn_count.c: QEMU TCG plugin counting the guest instructions executed between two marker
 * functions (README "Processor in the loop"). Arguments: begin=ADDR,end=ADDR (hex, the first
 * instruction of pil_mark_begin / pil_mark_end), out=FILE. Every translated block adds its
 * instruction count to a counter (inline, before it runs); each execution of the begin marker
 * snapshots the counter, each execution of the end marker records the difference. At exit FILE
 * gets one line "n sum min max" (instructions from the begin marker's return to the end marker's
 * first instruction, both included: the step call and its argument set-up count).
 *
 * Debian's QEMU 7.2 loads plugins but ships no qemu-plugin.h: the few declarations used here are
 * copied from that header's documented API (plugin API version 1). Build: gcc -shared -fPIC. */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);

void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb *tb, enum qemu_plugin_op op,
                                              void *ptr, uint64_t imm);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn,
                                            qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

static uint64_t counter, start, n, sum, lo = UINT64_MAX, hi;
static uint64_t begin_addr, end_addr;
static char out_path[4096];

static void on_begin(unsigned int vcpu, void *userdata) {
  (void)vcpu;
  (void)userdata;
  start = counter;
}

static void on_end(unsigned int vcpu, void *userdata) {
  uint64_t d = counter - start;
  (void)vcpu;
  (void)userdata;
  ++n;
  sum += d;
  lo = d < lo ? d : lo;
  hi = d > hi ? d : hi;
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb) {
  size_t k, count = qemu_plugin_tb_n_insns(tb);
  (void)id;
  qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &counter, count);
  for (k = 0; k < count; ++k) {
    struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, k);
    uint64_t addr = qemu_plugin_insn_vaddr(insn);
    if (addr == begin_addr) {
      qemu_plugin_register_vcpu_insn_exec_cb(insn, on_begin, QEMU_PLUGIN_CB_NO_REGS, NULL);
    } else if (addr == end_addr) {
      qemu_plugin_register_vcpu_insn_exec_cb(insn, on_end, QEMU_PLUGIN_CB_NO_REGS, NULL);
    }
  }
}

static void on_exit(qemu_plugin_id_t id, void *userdata) {
  FILE *f = fopen(out_path, "w");
  (void)id;
  (void)userdata;
  if (f != NULL) {
    fprintf(f, "%" PRIu64 " %" PRIu64 " %" PRIu64 " %" PRIu64 "\n", n, sum, n ? lo : 0, hi);
    fclose(f);
  }
}

__attribute__((visibility("default"))) int qemu_plugin_install(qemu_plugin_id_t id,
                                                               const qemu_info_t *info, int argc,
                                                               char **argv) {
  int k;
  (void)info;
  for (k = 0; k < argc; ++k) {
    if (strncmp(argv[k], "begin=", 6) == 0) {
      begin_addr = strtoull(argv[k] + 6, NULL, 16);
    } else if (strncmp(argv[k], "end=", 4) == 0) {
      end_addr = strtoull(argv[k] + 4, NULL, 16);
    } else if (strncmp(argv[k], "out=", 4) == 0 && strlen(argv[k]) - 4 < sizeof out_path) {
      strcpy(out_path, argv[k] + 4);
    } else {
      fprintf(stderr, "insn_count: unknown argument %s\n", argv[k]);
      return -1;
    }
  }
  if (begin_addr == 0 || end_addr == 0 || out_path[0] == '\0') {
    fprintf(stderr, "insn_count: needs begin=ADDR,end=ADDR,out=FILE\n");
    return -1;
  }
  qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
  qemu_plugin_register_atexit_cb(id, on_exit, NULL);
  return 0;
}
