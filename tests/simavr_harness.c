/* A test harness against libsimavr: runs an ELF on an ATmega2560 at 16 MHz, feeds bytes to
 * UART0 at chosen cycles and logs every port change and every byte sent on TX, each with
 * its cycle.
 *
 *   simavr_harness FIRMWARE.elf CYCLES INPUTS LOG
 *
 * INPUTS: lines "cycle byte" (ascending cycles): the byte is given to UART0's receiver
 * (UART_IRQ_INPUT) at that cycle. LOG: "P cycle port value" when a port's pins change
 * (IOPORT_IRQ_PIN_ALL), "T cycle byte" for each byte the firmware sends (UART_IRQ_OUTPUT).
 *
 * INPUTS "-pty": UART0 is a pseudo-terminal instead, whose name goes to stdout as
 * "PTY /dev/pts/N"; the simulation then runs no faster than real time, bytes written to
 * the terminal reach the receiver one a byte time apart, and TX bytes go back to it.
 * SIGTERM ends the run with the log complete.
 *
 * HARNESS_WATCH (environment): hex program addresses, comma-separated; "W cycle addr" is
 * logged each time an instruction at one of them is about to run.
 * HARNESS_MCU: the part (default atmega2560).
 * HARNESS_PCA9685: hex 7-bit I2C addresses, comma-separated: a PCA9685 model at each on the
 * TWI bus, which acknowledges its address and every byte written to it, keeps a register
 * pointer (auto-incremented when MODE1's AI bit is set; PRE_SCALE written only while MODE1's
 * SLEEP bit is set, as the chip) and logs "I cycle address register value" for each register
 * written. With it, two faults of Debian's simavr 1.6 TWI unit, which later versions fix,
 * are corrected here, so that firmware written to the datasheet runs: writing 1 to TWINT
 * does not clear it (the harness clears it after the write), and after SLA+W the status
 * reads 0x28 where the datasheet says 0x18 (the harness's TWSR read gives 0x18 then).
 */
#define _XOPEN_SOURCE 600
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "avr_twi.h"

static avr_t *avr;
static FILE *log_file;
static const char PORTS[] = "ABCDEFGHJKL";
static int last[sizeof PORTS];
static int pty = -1;
static volatile sig_atomic_t ended;

static void on_term(int sig)
{
    (void)sig;
    ended = 1;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static void on_port(struct avr_irq_t *irq, uint32_t value, void *param)
{
    int k = (int)(intptr_t)param;
    (void)irq;
    if ((int)(value & 0xFF) == last[k])
        return;
    last[k] = (int)(value & 0xFF);
    fprintf(log_file, "P %llu %c %u\n", (unsigned long long)avr->cycle, PORTS[k],
            (unsigned)(value & 0xFF));
}

static void on_tx(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    uint8_t b = (uint8_t)value;
    fprintf(log_file, "T %llu %u\n", (unsigned long long)avr->cycle, (unsigned)b);
    if (pty >= 0 && write(pty, &b, 1) != 1)
        ended = 1;
}

/* the next byte from the terminal, one byte time (11 bits at 57,143 baud) after the last */
static void pty_input(avr_irq_t *rx, double start)
{
    static unsigned long long ready;
    uint8_t b;
    double ahead = (double)avr->cycle / 16e6 - (now_s() - start);
    if (ahead > 0.001) {
        struct timespec d = {0, (long)(ahead * 1e9)};
        nanosleep(&d, NULL);
    }
    if (avr->cycle < ready)
        return;
    if (read(pty, &b, 1) == 1) {
        avr_raise_irq(rx, b);
        ready = avr->cycle + 3080;
    }
}

/* ---- PCA9685 models on the TWI bus ---- */
#define TWSR_ADDR 0xB9
#define TWCR_ADDR 0xBC
#define TWINT_BIT 0x80
#define TWSTA_BIT 0x20
#define TWSTO_BIT 0x10
#define TWEN_BIT 0x04

typedef struct {
    unsigned addr;                  /* 7-bit */
    uint8_t reg[256];
    int selected, pointer_set;
    uint8_t pointer;
} pca_t;

static pca_t pcas[8];
static int npca;
static avr_irq_t *twi_in;
static int twi_phase;               /* 0 idle, 1 after START, 2 SLA sent, 3 data */

static void pca_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    avr_twi_msg_irq_t v;
    (void)irq;
    (void)param;
    v.u.v = value;
    for (int k = 0; k < npca; k++) {
        pca_t *p = &pcas[k];
        if (v.u.twi.msg & TWI_COND_STOP)
            p->selected = 0;
        if (v.u.twi.msg & TWI_COND_START) {
            p->selected = (v.u.twi.addr >> 1) == p->addr && !(v.u.twi.addr & 1);
            p->pointer_set = 0;
            if (p->selected)
                avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
        }
        if (p->selected && (v.u.twi.msg & TWI_COND_WRITE)) {
            avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
            if (!p->pointer_set) {
                p->pointer = v.u.twi.data;
                p->pointer_set = 1;
            } else {
                uint8_t r = p->pointer;
                if (r != 0xFE || (p->reg[0] & 0x10))
                    p->reg[r] = v.u.twi.data;
                fprintf(log_file, "I %llu %x %u %u\n", (unsigned long long)avr->cycle,
                        p->addr, r, v.u.twi.data);
                if (p->reg[0] & 0x20)
                    p->pointer = (uint8_t)(r + 1);
            }
        }
    }
}

static void twcr_written(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr;
    (void)param;
    if (v & TWSTA_BIT)
        twi_phase = 1;
    else if (v & TWSTO_BIT)
        twi_phase = 0;
    else if ((v & TWINT_BIT) && (v & TWEN_BIT))
        twi_phase = twi_phase == 1 ? 2 : (twi_phase ? 3 : 0);
    if (v & TWINT_BIT)              /* simavr 1.6: writing 1 does not clear TWINT */
        a->data[TWCR_ADDR] &= (uint8_t)~TWINT_BIT;
}

static uint8_t twsr_read(struct avr_t *a, avr_io_addr_t addr, void *param)
{
    uint8_t s = a->data[addr];
    (void)param;
    if (twi_phase == 2 && (s & 0xF8) == 0x28)   /* simavr 1.6: 0x28 after SLA+W */
        s = (uint8_t)((s & 0x07) | 0x18);
    return s;
}

static void attach_pcas(void)
{
    const char *w = getenv("HARNESS_PCA9685");
    char *end;
    while (w && *w && npca < 8) {
        pcas[npca].addr = (unsigned)strtoul(w, &end, 16);
        npca++;
        w = *end == ',' ? end + 1 : NULL;
    }
    if (!npca)
        return;
    twi_in = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
                            pca_hook, NULL);
    avr_register_io_write(avr, TWCR_ADDR, twcr_written, NULL);
    avr_register_io_read(avr, TWSR_ADDR, twsr_read, NULL);
}

static unsigned watch[8];
static int watches;

static void read_watch(void)
{
    const char *w = getenv("HARNESS_WATCH");
    char *end;
    while (w && *w && watches < 8) {
        watch[watches++] = (unsigned)strtoul(w, &end, 16);
        w = *end == ',' ? end + 1 : NULL;
    }
}

static void log_watch(void)
{
    for (int k = 0; k < watches; k++)
        if (avr->pc == watch[k])
            fprintf(log_file, "W %llu %x\n", (unsigned long long)avr->cycle, watch[k]);
}

int main(int argc, char **argv)
{
    elf_firmware_t firmware;
    unsigned long long cycles, at[4096];
    unsigned bytes[4096];
    int inputs = 0, next = 0, state;
    uint32_t flags = 0;
    FILE *in;
    avr_irq_t *rx;

    if (argc != 5) {
        fprintf(stderr, "usage: %s FIRMWARE.elf CYCLES INPUTS LOG\n", argv[0]);
        return 2;
    }
    cycles = strtoull(argv[2], NULL, 10);
    if (strcmp(argv[3], "-pty") == 0) {
        pty = posix_openpt(O_RDWR | O_NOCTTY);
        if (pty < 0 || grantpt(pty) != 0 || unlockpt(pty) != 0)
            return 2;
        fcntl(pty, F_SETFL, O_NONBLOCK);
        printf("PTY %s\n", ptsname(pty));
        fflush(stdout);
    } else {
        in = fopen(argv[3], "r");
        if (!in)
            return 2;
        while (inputs < 4096 && fscanf(in, "%llu %u", &at[inputs], &bytes[inputs]) == 2)
            inputs++;
        fclose(in);
    }
    signal(SIGTERM, on_term);
    read_watch();
    memset(&firmware, 0, sizeof firmware);
    if (elf_read_firmware(argv[1], &firmware) != 0)
        return 2;
    avr = avr_make_mcu_by_name(getenv("HARNESS_MCU") ? getenv("HARNESS_MCU") : "atmega2560");
    if (!avr)
        return 2;
    avr_init(avr);
    firmware.frequency = 16000000;
    avr_load_firmware(avr, &firmware);
    avr->frequency = 16000000;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    log_file = fopen(argv[4], "w");
    if (!log_file)
        return 2;
    for (int k = 0; PORTS[k]; k++) {
        avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(PORTS[k]),
                                       IOPORT_IRQ_PIN_ALL);
        last[k] = -1;
        if (irq)
            avr_irq_register_notify(irq, on_port, (void *)(intptr_t)k);
    }
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_tx, NULL);
    attach_pcas();
    rx = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    double start = now_s();
    unsigned long long polled = 0;
    while (avr->cycle < cycles && !ended) {
        while (next < inputs && avr->cycle >= at[next])
            avr_raise_irq(rx, bytes[next++]);
        if (pty >= 0 && avr->cycle >= polled) {
            pty_input(rx, start);
            polled = avr->cycle + 1600;             /* every 100 us of the AVR's time */
        }
        if (watches)
            log_watch();
        state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "the firmware stopped at cycle %llu (state %d)\n",
                    (unsigned long long)avr->cycle, state);
            fclose(log_file);
            return 1;
        }
    }
    fclose(log_file);
    return 0;
}
