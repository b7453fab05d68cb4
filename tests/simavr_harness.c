/* A test harness against libsimavr: runs an ELF on an ATmega2560 at 16 MHz, feeds bytes to
 * UART0 at chosen cycles and logs every port change and every byte sent on TX, each with
 * its cycle.
 *
 *   simavr_harness FIRMWARE.elf CYCLES INPUTS LOG
 *
 * INPUTS: lines "cycle byte" (ascending cycles): the byte is given to UART0's receiver
 * (UART_IRQ_INPUT) at that cycle. LOG: "P cycle port value" when a port's pins change
 * (IOPORT_IRQ_PIN_ALL), "T cycle byte" for each byte the firmware sends (UART_IRQ_OUTPUT).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "avr_ioport.h"
#include "avr_uart.h"

static avr_t *avr;
static FILE *log_file;
static const char PORTS[] = "ABCDEFGHJKL";
static int last[sizeof PORTS];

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
    fprintf(log_file, "T %llu %u\n", (unsigned long long)avr->cycle, (unsigned)(value & 0xFF));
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
    in = fopen(argv[3], "r");
    if (!in)
        return 2;
    while (inputs < 4096 && fscanf(in, "%llu %u", &at[inputs], &bytes[inputs]) == 2)
        inputs++;
    fclose(in);
    memset(&firmware, 0, sizeof firmware);
    if (elf_read_firmware(argv[1], &firmware) != 0)
        return 2;
    avr = avr_make_mcu_by_name("atmega2560");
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
    rx = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    while (avr->cycle < cycles) {
        while (next < inputs && avr->cycle >= at[next])
            avr_raise_irq(rx, bytes[next++]);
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
