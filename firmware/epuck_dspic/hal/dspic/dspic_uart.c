/* dspic_uart.c: UART1 at 115200 8N1 (BRG from FCY), receive interrupt into the core's ring,
 * transmit interrupt draining a small port ring. */
#include "dspic_port.h"

void dspic_uart_init(void)
{
    U1MODE = 0;
    U1BRG = (uint16_t)(FCY / (16u * BAUD) - 1u);   /* 7 */
    U1STA = 0;                          /* RX interrupt per byte; TX when a slot frees */
    IPC2 = (uint16_t)((IPC2 & ~((7u << IPC2_U1RXIP_SHIFT) | (7u << IPC2_U1TXIP_SHIFT))) |
                      (IPL_UART_RX << IPC2_U1RXIP_SHIFT) | (IPL_UART_TX << IPC2_U1TXIP_SHIFT));
    IFS0 &= (uint16_t)~(IRQ0_U1RX | IRQ0_U1TX);
    IEC0 |= IRQ0_U1RX;
    U1MODE = UMODE_UARTEN;
    U1STA |= USTA_UTXEN;
}

/* ISR context: hand every received byte to the core's ring. */
EPK_ISR(_U1RXInterrupt)
{
    IFS0 &= (uint16_t)~IRQ0_U1RX;
    while (U1STA & USTA_URXDA)
        (void)epk_isr_uart_rx(&g_epk, (uint8_t)U1RXREG);
    if (U1STA & USTA_OERR) {            /* hardware FIFO overrun: a byte is lost */
        g_port.uart_overruns++;
        U1STA &= (uint16_t)~USTA_OERR;  /* resume reception */
    }
}

/* ISR context: move queued bytes into the 4-deep hardware FIFO. */
EPK_ISR(_U1TXInterrupt)
{
    struct epk_port *p = &g_port;
    IFS0 &= (uint16_t)~IRQ0_U1TX;
    while (!(U1STA & USTA_UTXBF) && p->tx_tail != p->tx_head) {
        U1TXREG = p->tx[p->tx_tail & (TX_RING - 1u)];
        p->tx_tail = (uint8_t)(p->tx_tail + 1u);
    }
    if (p->tx_tail == p->tx_head)
        IEC0 &= (uint16_t)~IRQ0_U1TX;
}

uint16_t hal_uart_tx_space(epk_port *p)
{
    return (uint16_t)(TX_RING - (uint8_t)(p->tx_head - p->tx_tail));
}

void hal_uart_tx_write(epk_port *p, const uint8_t *data, uint16_t n)
{
    uint16_t i;
    for (i = 0; i < n; i++) {
        p->tx[p->tx_head & (TX_RING - 1u)] = data[i];
        p->tx_head = (uint8_t)(p->tx_head + 1u);
    }
    IEC0 |= IRQ0_U1TX;                  /* the interrupt fires while the FIFO has room */
    IFS0 |= IRQ0_U1TX;
}

uint8_t hal_uart_tx_busy(epk_port *p)
{
    return (uint8_t)(p->tx_head != p->tx_tail || !(U1STA & USTA_TRMT));
}
