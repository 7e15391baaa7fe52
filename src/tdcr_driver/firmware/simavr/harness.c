/* tdcr_uno_sim: the rig's Arduino Uno + Adafruit Motor Shield v2 emulated with simavr, for
 * firmware-in-the-loop tests of tdcr_driver.
 *
 *   tdcr_uno_sim FIRMWARE.elf --port PATH [--log PATH] [--reset-delay-ms MS]
 *                [--adc MV0,MV1] [--no-pca] [--log-rx] [--nice N]
 *
 * - Runs FIRMWARE.elf on an ATmega328P at 16 MHz, paced to wall-clock time (CLOCK_MONOTONIC),
 *   so millis() tracks real time.
 * - UART0 is a pseudo-terminal; PATH becomes a symlink to its slave (like
 *   /dev/serial/by-id/...). Host -> MCU bytes enter simavr's UART FIFO only while it signals
 *   XON, at 115200 baud as on the wire.
 * - The MCU is held in reset until a client opens the port; every open resets it (the Uno's
 *   DTR auto-reset) and holds it in reset for --reset-delay-ms (default 300: the bootloader's
 *   wait). Closing the port does not reset the MCU; its output is then dropped.
 * - A PCA9685 register file at I2C address 0x60 (the shield's) on the TWI bus: register
 *   pointer, MODE1 auto-increment (AI, bit 5), LEDn_ON/OFF. --no-pca leaves the address
 *   unanswered (NACK: a missing or dead shield).
 * - A0/A1 read constant voltages (--adc, millivolts, default 500,1000 of AVCC = 5000).
 *
 * - --nice N: run at this scheduling priority (e.g. -10 as root: the emulated board stands
 *   for hardware with a CPU of its own, so tests on a loaded machine keep its timing).
 *
 * The log (--log, default stderr; line-buffered; times are CLOCK_MONOTONIC seconds, the same
 * clock as Python's time.monotonic()):
 *   T READY pty=/dev/pts/N          the port exists
 *   T OPEN | T CLOSE                a client opened / closed the port
 *   T RESET                         the MCU leaves reset and starts the firmware
 *   T I2C addr=0x60 reg=0xRR data=HH HH ...   one write transaction to the PCA9685
 *   T PWM ch=C on=ON off=OFF        a channel's registers after a transaction that wrote them
 *   T MOTOR m=M dir=FORWARD|BACKWARD|RELEASE|BRAKE duty=D   a motor's state changed (the
 *                                   TB6612 inputs: PWM 8/IN2 9/IN1 10 for M1, 13/12/11 for M2)
 *   T UNPLUG                        SIGUSR1: the port hung up and a new pty replaces it
 *                                   (USB unplug + replug); the MCU is unpowered until opened
 *   T RX n=N                        (--log-rx) N host bytes entered the MCU's UART
 *   T EXIT reason                   the harness stops (SIGTERM/SIGINT, firmware crash)
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <avr_adc.h>
#include <avr_twi.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_io.h>
#include <sim_irq.h>

#define F_CPU_HZ 16000000.0
#define PCA_ADDR 0x60
#define MAX_LAG_S 0.02          /* behind wall time by more than this: slip, don't burst */
#define RX_CAP 65536
#define TX_CAP 65536

static FILE *g_log;
static volatile sig_atomic_t g_stop;

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void logf_(const char *fmt, ...) {
  va_list ap;
  fprintf(g_log, "%.6f ", mono());
  va_start(ap, fmt);
  vfprintf(g_log, fmt, ap);
  va_end(ap);
  fputc('\n', g_log);
  fflush(g_log);
}

/* ------------------------------------------------------------------ UART <-> pty */
static uint8_t g_rx[RX_CAP];   /* host -> MCU, waiting for XON */
static size_t g_rx_len;
static uint8_t g_tx[TX_CAP];   /* MCU -> host, flushed to the pty after each slice */
static size_t g_tx_len;
static int g_xon = 1;

static void uart_out_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  if (g_tx_len < TX_CAP) g_tx[g_tx_len++] = (uint8_t)value;
}
static void uart_xon_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  g_xon = 1;
}
static void uart_xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  g_xon = 0;
}

/* ------------------------------------------------------------------ PCA9685 */
typedef struct {
  avr_irq_t *irq;        /* [TWI_IRQ_INPUT, TWI_IRQ_OUTPUT] of this part */
  int present;
  int selected;          /* addressed in the current transaction (1 write, 2 read) */
  int index;             /* bytes written in this transaction */
  uint8_t ptr;           /* register pointer */
  uint8_t start_reg;
  uint8_t regs[256];
  uint8_t data[64];
  int n_data;
  uint32_t touched;      /* channels written in this transaction */
  int motor[2];          /* last logged signed duty, or a code for BRAKE */
  const char *motor_dir[2];
} pca_t;

static pca_t g_pca;
static const int MOTOR_PWM[2] = {8, 13}, MOTOR_IN1[2] = {10, 11}, MOTOR_IN2[2] = {9, 12};

static void pca_reset(pca_t *p) {   /* power-on register values (datasheet: MODE1 0x11) */
  memset(p->regs, 0, sizeof p->regs);
  p->regs[0x00] = 0x11;
  p->regs[0x01] = 0x04;
  p->regs[0xFE] = 0x1E;
  for (int ch = 0; ch < 16; ch++) p->regs[0x06 + 4 * ch + 3] = 0x10;   /* LEDn full off */
  p->ptr = 0;
  p->selected = 0;
  p->motor[0] = p->motor[1] = 0;
  p->motor_dir[0] = p->motor_dir[1] = "RELEASE";
}

static void pca_channel(const pca_t *p, int ch, unsigned *on, unsigned *off) {
  const uint8_t *r = p->regs + 0x06 + 4 * ch;
  *on = r[0] | (r[1] << 8);
  *off = r[2] | (r[3] << 8);
}

/* Logic level of a channel used as a digital output: full on, or a PWM with duty > 0. */
static unsigned channel_duty(const pca_t *p, int ch) {
  unsigned on, off;
  pca_channel(p, ch, &on, &off);
  if (off & 0x1000) return 0;           /* full off wins */
  if (on & 0x1000) return 4096;
  return (off - on) & 0x0FFF;
}

static void pca_end_transaction(pca_t *p) {
  if (p->selected == 1 && p->index > 0) {
    char buf[64 * 3 + 1];
    int k = 0;
    for (int i = 0; i < p->n_data; i++) k += sprintf(buf + k, " %02X", p->data[i]);
    buf[k] = 0;
    logf_("I2C addr=0x%02X reg=0x%02X data=%s", PCA_ADDR, p->start_reg, k ? buf + 1 : "");
    for (int ch = 0; ch < 16; ch++) {
      if (!(p->touched & (1u << ch))) continue;
      unsigned on, off;
      pca_channel(p, ch, &on, &off);
      logf_("PWM ch=%d on=%u off=%u", ch, on, off);
    }
    for (int m = 0; m < 2; m++) {
      int in1 = channel_duty(p, MOTOR_IN1[m]) > 0, in2 = channel_duty(p, MOTOR_IN2[m]) > 0;
      unsigned pwm = channel_duty(p, MOTOR_PWM[m]);
      int duty = pwm >= 4096 ? 4095 : (int)pwm;
      const char *dir = in1 && !in2 ? "FORWARD" : !in1 && in2 ? "BACKWARD"
                        : in1 && in2 ? "BRAKE" : "RELEASE";
      int signed_duty = !strcmp(dir, "FORWARD") ? duty : !strcmp(dir, "BACKWARD") ? -duty : 0;
      if (strcmp(dir, p->motor_dir[m]) || signed_duty != p->motor[m]) {
        p->motor_dir[m] = dir;
        p->motor[m] = signed_duty;
        logf_("MOTOR m=%d dir=%s duty=%d", m + 1, dir, signed_duty);
      }
    }
  }
  p->selected = 0;
  p->index = 0;
  p->n_data = 0;
  p->touched = 0;
}

static void pca_twi_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  pca_t *p = param;
  avr_twi_msg_irq_t v;
  v.u.v = value;
  if (v.u.twi.msg & TWI_COND_STOP) pca_end_transaction(p);
  if (v.u.twi.msg & TWI_COND_START) {
    if (p->selected) pca_end_transaction(p);     /* repeated start */
    if (p->present && (v.u.twi.addr >> 1) == PCA_ADDR) {
      p->selected = (v.u.twi.addr & 1) ? 2 : 1;
      avr_raise_irq(p->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
    }
  }
  if (!p->selected) return;
  if (v.u.twi.msg & TWI_COND_WRITE) {
    avr_raise_irq(p->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
    uint8_t d = v.u.twi.data;
    if (p->index == 0) {
      p->ptr = p->start_reg = d;
    } else {
      if (p->n_data < (int)sizeof p->data) p->data[p->n_data++] = d;
      p->regs[p->ptr] = d;
      if (p->ptr >= 0x06 && p->ptr <= 0x45) p->touched |= 1u << ((p->ptr - 0x06) / 4);
      if (p->regs[0x00] & 0x20) p->ptr++;       /* MODE1.AI: register auto-increment */
    }
    p->index++;
  }
  if (v.u.twi.msg & TWI_COND_READ) {
    avr_raise_irq(p->irq + TWI_IRQ_INPUT,
                  avr_twi_irq_msg(TWI_COND_READ, v.u.twi.addr, p->regs[p->ptr]));
    if (p->regs[0x00] & 0x20) p->ptr++;
  }
}

/* ------------------------------------------------------------------ main */
static volatile sig_atomic_t g_unplug;
static void on_signal(int sig) { (void)sig; g_stop = 1; }
static void on_usr1(int sig) { (void)sig; g_unplug = 1; }

/* A new pty behind PATH (the old one hangs up): the USB cable pulled and plugged back. */
static int make_port(const char *port, char *slave_name, size_t size) {
  int master, slave;
  if (openpty(&master, &slave, NULL, NULL, NULL)) { perror("openpty"); return -1; }
  struct termios tio;
  tcgetattr(slave, &tio);
  cfmakeraw(&tio);
  cfsetspeed(&tio, B115200);
  tcsetattr(slave, TCSANOW, &tio);
  snprintf(slave_name, size, "%s", ttyname(slave));
  close(slave);   /* only the client holds the slave: POLLHUP <=> port closed */
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s.new", port);
  unlink(tmp);
  if (symlink(slave_name, tmp) || rename(tmp, port)) { perror(port); close(master); return -1; }
  return master;
}
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) { (void)avr; (void)how_long; }

static void usage(const char *argv0) {
  fprintf(stderr, "usage: %s FIRMWARE.elf --port PATH [--log PATH] [--reset-delay-ms MS] "
          "[--adc MV0,MV1] [--no-pca] [--log-rx] [--nice N]\n", argv0);
  exit(2);
}

int main(int argc, char **argv) {
  const char *elf = NULL, *port = NULL, *log_path = NULL;
  double reset_delay_s = 0.3;
  unsigned adc_mv[2] = {500, 1000};
  int log_rx = 0;
  g_pca.present = 1;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--port") && i + 1 < argc) port = argv[++i];
    else if (!strcmp(argv[i], "--log") && i + 1 < argc) log_path = argv[++i];
    else if (!strcmp(argv[i], "--reset-delay-ms") && i + 1 < argc)
      reset_delay_s = atof(argv[++i]) * 1e-3;
    else if (!strcmp(argv[i], "--adc") && i + 1 < argc) {
      if (sscanf(argv[++i], "%u,%u", &adc_mv[0], &adc_mv[1]) != 2) usage(argv[0]);
    } else if (!strcmp(argv[i], "--no-pca")) g_pca.present = 0;
    else if (!strcmp(argv[i], "--log-rx")) log_rx = 1;
    else if (!strcmp(argv[i], "--nice") && i + 1 < argc) {
      if (setpriority(PRIO_PROCESS, 0, atoi(argv[++i])))
        fprintf(stderr, "tdcr_uno_sim: --nice ignored: %s\n", strerror(errno));
    }
    else if (argv[i][0] != '-' && !elf) elf = argv[i];
    else usage(argv[0]);
  }
  if (!elf || !port) usage(argv[0]);
  g_log = stderr;
  if (log_path && !(g_log = fopen(log_path, "a"))) { perror(log_path); return 1; }

  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(elf, &fw)) { fprintf(stderr, "cannot read %s\n", elf); return 1; }
  avr_t *avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) { fprintf(stderr, "simavr has no atmega328p\n"); return 1; }
  avr_init(avr);
  avr->log = 0;
  fw.frequency = (uint32_t)F_CPU_HZ;
  avr_load_firmware(avr, &fw);
  avr->frequency = (uint32_t)F_CPU_HZ;
  avr->vcc = avr->avcc = avr->aref = 5000;
  avr->sleep = no_sleep;   /* pacing is ours */

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          uart_out_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          uart_xon_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          uart_xoff_hook, NULL);
  avr_irq_t *uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);

  static const char *pca_names[2] = {"pca9685.in", "pca9685.out"};
  g_pca.irq = avr_alloc_irq(&avr->irq_pool, 0, 2, pca_names);
  avr_irq_register_notify(g_pca.irq + TWI_IRQ_OUTPUT, pca_twi_hook, &g_pca);
  avr_connect_irq(g_pca.irq + TWI_IRQ_INPUT,
                  avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
  avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
                  g_pca.irq + TWI_IRQ_OUTPUT);
  pca_reset(&g_pca);
  avr_irq_t *adc0 = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0);
  avr_irq_t *adc1 = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC1);

  char slave_name[256];
  int master = make_port(port, slave_name, sizeof slave_name);
  if (master < 0) return 1;

  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  signal(SIGUSR1, on_usr1);
  prctl(PR_SET_PDEATHSIG, SIGTERM);        /* never outlive the test that started us */
  signal(SIGPIPE, SIG_IGN);
  logf_("READY pty=%s", slave_name);

  int is_open = 0, running = 0;
  double boot_at = -1.0, t_base = 0.0;
  avr_cycle_count_t cycle_base = 0;
  const char *exit_reason = "signal";
  while (!g_stop) {
    if (g_unplug) {                        /* power lost: the MCU stops until the next open */
      g_unplug = 0;
      close(master);
      logf_("UNPLUG");
      master = make_port(port, slave_name, sizeof slave_name);
      if (master < 0) { exit_reason = "replug failed"; g_stop = 2; break; }
      is_open = running = 0;
      boot_at = -1.0;
      g_rx_len = g_tx_len = 0;
      pca_reset(&g_pca);
      logf_("READY pty=%s", slave_name);
    }
    double now = mono();
    struct pollfd pfd = {master, POLLIN, 0};
    poll(&pfd, 1, 0);
    int open_now = !(pfd.revents & POLLHUP);
    if (open_now && !is_open) {            /* DTR: reset, held for the bootloader's wait */
      is_open = 1;
      logf_("OPEN");
      tcflush(master, TCIOFLUSH);
      running = 0;
      boot_at = now + reset_delay_s;
      g_rx_len = g_tx_len = 0;
    } else if (!open_now && is_open) {
      is_open = 0;
      g_rx_len = 0;
      logf_("CLOSE");
    }
    if (!running && boot_at >= 0 && now >= boot_at) {
      avr_reset(avr);
      pca_reset(&g_pca);
      avr_raise_irq(adc0, adc_mv[0]);
      avr_raise_irq(adc1, adc_mv[1]);
      g_xon = 1;
      g_rx_len = g_tx_len = 0;
      running = 1;
      boot_at = -1.0;
      t_base = now;
      cycle_base = avr->cycle;
      logf_("RESET");
    }
    if (is_open && (pfd.revents & POLLIN)) {
      ssize_t n = read(master, g_rx + g_rx_len, RX_CAP - g_rx_len);
      if (n > 0 && running) g_rx_len += (size_t)n;
    }
    if (running) {
      double lag = (now - t_base) - (double)(avr->cycle - cycle_base) / F_CPU_HZ;
      if (lag > MAX_LAG_S) {              /* a loaded machine: slip rather than burst */
        t_base += lag - MAX_LAG_S;
      }
      avr_cycle_count_t target = cycle_base + (avr_cycle_count_t)((now - t_base) * F_CPU_HZ);
      size_t fed = 0;
      while (avr->cycle < target) {
        if (fed < g_rx_len && g_xon) avr_raise_irq(uart_in, g_rx[fed++]);
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
          exit_reason = state == cpu_Done ? "firmware stopped" : "firmware crashed";
          g_stop = 2;
          break;
        }
      }
      if (fed) {
        if (log_rx) logf_("RX n=%zu", fed);
        memmove(g_rx, g_rx + fed, g_rx_len - fed);
        g_rx_len -= fed;
      }
      if (g_tx_len) {
        if (is_open) {
          ssize_t w = write(master, g_tx, g_tx_len);
          (void)w;                          /* a full pty buffer drops, as USB would */
        }
        g_tx_len = 0;
      }
    }
    struct timespec ts = {0, running ? 200000 : 1000000};
    nanosleep(&ts, NULL);
  }
  logf_("EXIT %s", exit_reason);
  unlink(port);
  close(master);
  return g_stop == 2 ? 1 : 0;
}
