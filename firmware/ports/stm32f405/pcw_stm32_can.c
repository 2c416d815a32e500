/*
 * pcw_stm32_can.c - bxCAN driver of the STM32F405 port: CAN1 (bus 0, the protocol) and CAN2
 * (bus 1, the drive bus of CiA 402 drives, issue 15).
 *
 * References (RM0090 Rev 19):
 *   §32.4   operating modes (initialisation, normal, sleep; INRQ/INAK, SLEEP/SLAK)
 *   §32.7.1 TX handling (three mailboxes, TXFP chronological order, RQCP/TXOK, ABRQ)
 *   §32.7.3 RX handling (two 3-deep FIFOs, FMP, FOVR, RFOM)
 *   §32.7.4 identifier filtering (16-bit identifier list), §32.7.5 filter priority
 *   §32.7.6 error management (TEC/REC, error warning/passive, bus-off, ABOM, recovery sequence)
 *   §32.7.7 bit timing, §32.8 interrupts, §32.9 registers
 *   §32.3.2 / §32.7.4 dual CAN: CAN2 is the slave cell, the 28 filter banks and their registers
 *   live in CAN1 (CAN1 must be clocked for CAN2 to work), CAN_FMR.CAN2SB splits them (reset 14:
 *   banks 0..13 CAN1, 14..27 CAN2); §8.3.7 GPIO alternate function (CAN1, CAN2 = AF9),
 *   datasheet DS8626 Table 9 (pin functions)
 * Errata: ES0182 (STM32F40x/41x) lists no bxCAN silicon limitation that this driver relies on
 *   working around, to our knowledge; the Cortex-M4F erratum 776924 is handled in the startup
 *   code (lazy FPU stacking off), which matters here because these ISRs are short.
 * Design:
 *   - Two instances of one driver (pcw_can_drv_t), by bus: CAN1 = bus 0, CAN2 = bus 1. Each has
 *     its registers, interrupts, pins, filter banks, TX queue and error state; frames carry
 *     their bus (pcw_can_frame_t.bus) in and out.
 *   - RX: FIFO 0 carries the control-loop inputs (CAN1: drive states, SimTick; CAN2: the drives'
 *     TPDOs), FIFO 1 the rest (CAN1: the host's messages, tools/gen_rx_ids.py decides from the
 *     DBC; CAN2: heartbeats, EMCY, SDO answers, from build/gen/pcw_cia402_cfg.h). Both FIFO ISRs run at one priority and
 *     hand each frame to pcw_stm32_can_on_rx(), i.e. into the application's SPSC ring. Overruns
 *     (FOVR) are counted as rx_overruns. RFLM = 0: on overrun the newest frame replaces the last
 *     one, the fresher data being the more useful to a controller.
 *   - TX: a bounded software FIFO (PCW_CFG_CAN_TXQ_LEN) feeds the three mailboxes from the TX
 *     ISR. TXFP = 1 keeps the mailboxes in request order, so frames leave in the order the
 *     application queued them (it queues by priority) and no two frames of one ID are
 *     reordered. A full queue returns PCW_ERR_BUSY and counts a tx_overrun. A mailbox that
 *     makes no progress for a whole tick (no acknowledgement, or starved) is aborted with the
 *     others and the queue: stale frames are dropped (tx_overruns), so nothing leaves more than
 *     2..4 ms after it was queued.
 *   - Errors: LEC is read on every error interrupt and counted by type; error warning/passive
 *     are read from CAN_ESR when the status is asked for.
 *   - Bus-off recovery policy (ABOM = 0, manual with back-off): entering bus-off aborts the
 *     mailboxes and drops the software queue (stale torque commands must never go out late;
 *     the dropped frames count as tx_overruns). The main loop then waits the back-off
 *     (10 ms, doubling on every further bus-off to at most 1 s; back to 10 ms after 1 s
 *     error-active) and requests recovery: init mode and back, after which the controller
 *     itself waits for 128 x 11 recessive bits (§32.7.6) before it sends again. A shorted or
 *     mis-terminated bus therefore cannot make the node hammer it.
 * Assumptions: CAN kernel clock = APB1 = 42 MHz; a transceiver (e.g. TJA1051, SN65HVD23x) on
 *   the pins of PCW_CFG_CAN1_PINS / PCW_CFG_CAN2_PINS; 11-bit IDs only (neither bus uses others).
 *   Resetting CAN1 (RCC) clears the shared filter banks, so a re-initialisation of CAN1 must be
 *   followed by one of CAN2 (main.c does); CAN2's init never resets CAN1.
 * Limitations: no time-triggered mode; no
 *   hardware timestamps (the RX ISR stamps frames with pcw_port_time_us()); LEC error counting
 *   may miss errors that occur faster than the ISR runs (the hardware keeps only the last one).
 * Not yet tested on hardware. The pure parts (bit timing, filter plan) are unit-tested on the
 *   host; everything that touches registers has been reviewed against RM0090 only.
 */
#include "pcw_stm32.h"
#include "pcw_stm32_can_calc.h"
#include "pcw_cia402_cfg.h"
#include "pcw_rx_ids.h"
#include "stm32f405_regs.h"

/* Sample point target (per mille): CiA 301's recommendation of 87.5 %. From 42 MHz the closest
 * exact timing is 14 tq with 12 before the sample point, 85.7 % (see the README table). */
#define PCW_CAN_SAMPLE_PERMILLE 875u
#define PCW_CAN_MODE_POLL_LIMIT 100000u

#define TXQ_MASK (PCW_CFG_CAN_TXQ_LEN - 1u)

typedef struct {
    stm32_can_t *regs;
    uint8_t bus;
    uint8_t bank0;              /* first filter bank of this controller */
    uint8_t irq_tx, irq_rx0, irq_rx1, irq_sce;
    pcw_can_frame_t txq[PCW_CFG_CAN_TXQ_LEN];
    volatile uint32_t txq_head; /* next slot to write (main loop, under the critical section) */
    volatile uint32_t txq_tail; /* next slot to send (TX ISR or main loop, same) */
    pcw_can_status_t st;        /* counters; state and TEC/REC are read live from CAN_ESR */
    bool started;
    volatile bool bus_off;      /* set by the SCE ISR, cleared by the recovery */
    uint64_t bus_off_at_us;
    uint64_t active_since_us;
    uint32_t backoff_ms;
    bool recovering;
    uint32_t mb_seq[3];  /* loads per mailbox (incremented by mailbox_load) */
    uint32_t mb_seen[3]; /* mb_seq at the previous poll */
} pcw_can_drv_t;

static pcw_can_drv_t s_can[PCW_STM32_CAN_CONTROLLERS];

static pcw_can_drv_t *drv(uint8_t bus)
{
    return bus < PCW_STM32_CAN_CONTROLLERS ? &s_can[bus] : NULL;
}

static pcw_status_t wait_msr(const pcw_can_drv_t *d, uint32_t mask, uint32_t value)
{
    for (uint32_t i = 0u; i < PCW_CAN_MODE_POLL_LIMIT; ++i) {
        if ((d->regs->MSR & mask) == value) {
            return PCW_OK;
        }
    }
    return PCW_ERR_NOT_READY;
}

static void gpio_af9(stm32_gpio_t *g, uint32_t pin, bool pull_up)
{
    const uint32_t sh2 = 2u * pin;
    g->MODER = (g->MODER & ~(3u << sh2)) | (GPIO_MODE_AF << sh2);
    g->OTYPER &= ~(1u << pin);
    g->OSPEEDR = (g->OSPEEDR & ~(3u << sh2)) | (GPIO_SPEED_HIGH << sh2);
    g->PUPDR = (g->PUPDR & ~(3u << sh2)) | ((pull_up ? GPIO_PULL_UP : 0u) << sh2);
    const uint32_t sh4 = 4u * (pin % 8u);
    g->AFR[pin / 8u] = (g->AFR[pin / 8u] & ~(0xFu << sh4)) | (9u << sh4);
}

static void pins_init(uint8_t bus)
{
    if (bus != 0u) {
        STM32_RCC->AHB1ENR |= RCC_AHB1ENR_GPIOBEN;
        (void)STM32_RCC->AHB1ENR;
#if PCW_CFG_CAN2_PINS == 0
        gpio_af9(STM32_GPIOB, 12u, true); /* CAN2_RX */
        gpio_af9(STM32_GPIOB, 13u, false); /* CAN2_TX */
#elif PCW_CFG_CAN2_PINS == 1
        gpio_af9(STM32_GPIOB, 5u, true);
        gpio_af9(STM32_GPIOB, 6u, false);
#else
#error "PCW_CFG_CAN2_PINS must be 0 (PB12/PB13) or 1 (PB5/PB6)"
#endif
        return;
    }
#if PCW_CFG_CAN1_PINS == 0
    STM32_RCC->AHB1ENR |= RCC_AHB1ENR_GPIOBEN;
    (void)STM32_RCC->AHB1ENR;
    /* RX pulled up: a missing transceiver reads recessive instead of floating. */
    gpio_af9(STM32_GPIOB, 8u, true);
    gpio_af9(STM32_GPIOB, 9u, false);
#elif PCW_CFG_CAN1_PINS == 1
    STM32_RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    (void)STM32_RCC->AHB1ENR;
    gpio_af9(STM32_GPIOA, 11u, true);
    gpio_af9(STM32_GPIOA, 12u, false);
#else
#error "PCW_CFG_CAN1_PINS must be 0 (PB8/PB9) or 1 (PA11/PA12)"
#endif
}

static void nvic_disable(uint32_t irq)
{
    CM4_NVIC_ICER[irq / 32u] = 1u << (irq % 32u);
}

static void nvic_enable(uint32_t irq, uint32_t prio)
{
    CM4_NVIC_IPR[irq] = (uint8_t)(prio << 4);
    CM4_NVIC_ICPR[irq / 32u] = 1u << (irq % 32u);
    CM4_NVIC_ISER[irq / 32u] = 1u << (irq % 32u);
}

/* The filter banks of controller d (the registers are CAN1's for both; only d's banks are
 * touched, so the other controller keeps its filters). */
static pcw_status_t filters_init(const pcw_can_drv_t *d)
{
    static const uint16_t ids0[PCW_RX_ID_COUNT] = PCW_RX_IDS;
    static const uint8_t fifos0[PCW_RX_ID_COUNT] = PCW_RX_FIFOS;
    static const uint16_t ids1[PCW_CIA402_RX_ID_COUNT] = PCW_CIA402_RX_IDS;
    static const uint8_t fifos1[PCW_CIA402_RX_ID_COUNT] = PCW_CIA402_RX_FIFOS;
    pcw_stm32_can_filters_t plan;
    const pcw_status_t rc = d->bus == 0u
                                ? pcw_stm32_can_filters(ids0, fifos0, PCW_RX_ID_COUNT, &plan)
                                : pcw_stm32_can_filters(ids1, fifos1, PCW_CIA402_RX_ID_COUNT, &plan);
    if (rc != PCW_OK) {
        return rc;
    }
    stm32_can_t *const can = STM32_CAN1;
    const uint32_t mine = ((1u << PCW_STM32_CAN_BANKS) - 1u) << d->bank0;
    can->FMR |= CAN_FMR_FINIT;
    /* CAN2SB keeps its reset value: banks 0..13 CAN1, 14..27 CAN2 */
    can->FMR = (can->FMR & ~(0x3Fu << CAN_FMR_CAN2SB_POS)) |
               ((uint32_t)PCW_STM32_CAN_BANKS << CAN_FMR_CAN2SB_POS);
    can->FA1R &= ~mine;
    uint32_t list = 0u, fifo1 = 0u;
    for (uint32_t b = 0u; b < plan.n_banks; ++b) {
        const uint32_t k = d->bank0 + b;
        can->FB[k].FR1 = plan.bank[b].fr1;
        can->FB[k].FR2 = plan.bank[b].fr2;
        list |= 1u << k;
        if (plan.bank[b].fifo != 0u) {
            fifo1 |= 1u << k;
        }
    }
    can->FM1R = (can->FM1R & ~mine) | list;   /* identifier list */
    can->FS1R &= ~mine;                       /* 16-bit scale */
    can->FFA1R = (can->FFA1R & ~mine) | fifo1;
    can->FA1R |= list;
    can->FMR &= ~CAN_FMR_FINIT;
    return PCW_OK;
}

pcw_status_t pcw_stm32_can_init(uint8_t bus, uint32_t bitrate)
{
    pcw_stm32_can_timing_t tm;
    pcw_can_drv_t *const d = drv(bus);
    if (d == NULL || (bitrate != 1000000u && bitrate != 500000u)) {
        return PCW_ERR_ARG;
    }
    pcw_status_t rc = pcw_stm32_can_timing(PCW_STM32_APB1_HZ, bitrate, PCW_CAN_SAMPLE_PERMILLE, &tm);
    if (rc != PCW_OK) {
        return rc;
    }
    static const uint8_t irqs[PCW_STM32_CAN_CONTROLLERS][4] = {
        {STM32_IRQ_CAN1_TX, STM32_IRQ_CAN1_RX0, STM32_IRQ_CAN1_RX1, STM32_IRQ_CAN1_SCE},
        {STM32_IRQ_CAN2_TX, STM32_IRQ_CAN2_RX0, STM32_IRQ_CAN2_RX1, STM32_IRQ_CAN2_SCE}};
    /* A retry after a failed start: no CAN interrupt may run while the state is reset. */
    for (uint32_t k = 0u; k < 4u; ++k) {
        nvic_disable(irqs[bus][k]);
    }
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    *d = (pcw_can_drv_t){0};
    d->bus = bus;
    d->regs = bus == 0u ? STM32_CAN1 : STM32_CAN2;
    d->bank0 = bus == 0u ? 0u : (uint8_t)PCW_STM32_CAN_BANKS;
    d->irq_tx = irqs[bus][0];
    d->irq_rx0 = irqs[bus][1];
    d->irq_rx1 = irqs[bus][2];
    d->irq_sce = irqs[bus][3];
    d->backoff_ms = PCW_CFG_CAN_BACKOFF_MIN_MS;

    pins_init(bus);
    /* CAN2 is the slave cell: it needs CAN1's clock (the filters are CAN1's) */
    STM32_RCC->APB1ENR |= RCC_APB1ENR_CAN1EN | (bus != 0u ? RCC_APB1ENR_CAN2EN : 0u);
    (void)STM32_RCC->APB1ENR;
    const uint32_t rst = bus == 0u ? RCC_APB1RSTR_CAN1RST : RCC_APB1RSTR_CAN2RST;
    STM32_RCC->APB1RSTR |= rst;
    STM32_RCC->APB1RSTR &= ~rst;

    stm32_can_t *const can = d->regs;
    /* After reset the cell is in sleep mode: request init mode and leave sleep (§32.4.1). */
    can->MCR = (can->MCR & ~CAN_MCR_SLEEP) | CAN_MCR_INRQ;
    rc = wait_msr(d, CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK);
    if (rc != PCW_OK) {
        return rc;
    }
    /* TXFP: request order; ABOM off (manual recovery, above); NART, RFLM, TTCM, AWUM off; DBF
     * (freeze while debugging) on. */
    can->MCR = CAN_MCR_INRQ | CAN_MCR_TXFP | CAN_MCR_DBF;
    can->BTR = tm.btr;
    rc = filters_init(d);
    if (rc != PCW_OK) {
        return rc;
    }
    can->IER = CAN_IER_TMEIE | CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_FMPIE1 |
               CAN_IER_FOVIE1 | CAN_IER_EWGIE | CAN_IER_EPVIE | CAN_IER_BOFIE | CAN_IER_LECIE |
               CAN_IER_ERRIE;
    can->ESR = 7u << CAN_ESR_LEC_POS; /* LEC = "set by software": the next error shows */
    /* Both controllers' RX at one level: one producer of the application's RX ring at a time */
    nvic_enable(d->irq_rx0, PCW_STM32_PRIO_CAN_RX);
    nvic_enable(d->irq_rx1, PCW_STM32_PRIO_CAN_RX);
    nvic_enable(d->irq_tx, PCW_STM32_PRIO_CAN_TX);
    nvic_enable(d->irq_sce, PCW_STM32_PRIO_CAN_SCE);

    /* Normal mode: the cell joins after 11 recessive bits (§32.4.2). */
    can->MCR &= ~CAN_MCR_INRQ;
    rc = wait_msr(d, CAN_MSR_INAK, 0u);
    if (rc != PCW_OK) {
        return rc;
    }
    d->started = true;
    return PCW_OK;
}

/* Load one frame into an empty mailbox; the caller has checked TME. */
static void mailbox_load(pcw_can_drv_t *d, uint32_t mb, const pcw_can_frame_t *f)
{
    stm32_can_txmb_t *const m = &d->regs->TX[mb];
    uint32_t w[2] = {0u, 0u};
    for (uint32_t i = 0u; i < f->len; ++i) {
        w[i / 4u] |= (uint32_t)f->data[i] << (8u * (i % 4u));
    }
    m->TDTR = f->len;
    m->TDLR = w[0];
    m->TDHR = w[1];
    const uint32_t rtr = (f->flags & PCW_CAN_FLAG_RTR) != 0u ? CAN_XIR_RTR : 0u;
    m->TIR = (f->id << CAN_XIR_STID_POS) | rtr | CAN_TIR_TXRQ;
    ++d->mb_seq[mb];
}

/* Move queued frames into free mailboxes. Called with the TX interrupt unable to preempt. */
static void tx_pump(pcw_can_drv_t *d)
{
    stm32_can_t *const can = d->regs;
    while (d->txq_tail != d->txq_head) {
        const uint32_t tsr = can->TSR;
        if ((tsr & CAN_TSR_TME_MASK) == 0u) {
            return;
        }
        /* CODE = the number of the next free mailbox (§32.9.2 CAN_TSR). */
        const uint32_t mb = (tsr >> CAN_TSR_CODE_POS) & 3u;
        if (mb > 2u) {
            return;
        }
        mailbox_load(d, mb, &d->txq[d->txq_tail & TXQ_MASK]);
        d->txq_tail = d->txq_tail + 1u;
    }
}

pcw_status_t pcw_stm32_can_send(const pcw_can_frame_t *frame)
{
    if (frame == NULL || frame->len > PCW_CAN_MAX_DLEN ||
        (frame->flags & (PCW_CAN_FLAG_ERR | PCW_CAN_FLAG_EXT)) != 0u ||
        frame->id > PCW_CAN_STD_ID_MAX) {
        return PCW_ERR_ARG;
    }
    pcw_can_drv_t *const d = drv(frame->bus);
    if (d == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t rc = PCW_OK;
    pcw_stm32_critical_enter();
    if (!d->started || d->bus_off) {
        rc = PCW_ERR_NOT_READY;
    } else if (d->txq_head - d->txq_tail >= PCW_CFG_CAN_TXQ_LEN) {
        ++d->st.tx_overruns;
        rc = PCW_ERR_BUSY;
    } else {
        d->txq[d->txq_head & TXQ_MASK] = *frame;
        d->txq_head = d->txq_head + 1u;
        tx_pump(d);
    }
    pcw_stm32_critical_exit();
    return rc;
}

static void tx_isr(pcw_can_drv_t *d)
{
    /* Acknowledge every completed request (RQCPx are rc_w1). */
    d->regs->TSR = CAN_TSR_RQCP0 | CAN_TSR_RQCP1 | CAN_TSR_RQCP2;
    tx_pump(d);
}

void CAN1_TX_IRQHandler(void)
{
    tx_isr(&s_can[0]);
}

void CAN2_TX_IRQHandler(void)
{
    tx_isr(&s_can[1]);
}

static void rx_fifo(pcw_can_drv_t *d, uint32_t n)
{
    stm32_can_t *const can = d->regs;
    volatile uint32_t *const rfr = n == 0u ? &can->RF0R : &can->RF1R;
    if ((*rfr & CAN_RFR_FOVR) != 0u) {
        ++d->st.rx_overruns;
        *rfr = CAN_RFR_FOVR;
    }
    /* At most the FIFO depth per interrupt: bounded work even if frames keep arriving. */
    for (uint32_t k = 0u; k < 3u && (*rfr & CAN_RFR_FMP_MASK) != 0u; ++k) {
        const stm32_can_fifomb_t *const m = &can->RX[n];
        const uint32_t rir = m->RIR;
        pcw_can_frame_t f = {0};
        f.bus = d->bus;
        if ((rir & CAN_XIR_IDE) != 0u) {
            f.id = rir >> CAN_XIR_EXID_POS;
            f.flags |= PCW_CAN_FLAG_EXT;
        } else {
            f.id = rir >> CAN_XIR_STID_POS;
        }
        if ((rir & CAN_XIR_RTR) != 0u) {
            f.flags |= PCW_CAN_FLAG_RTR;
        }
        const uint32_t dlc = m->RDTR & 0xFu;
        f.len = (uint8_t)(dlc > 8u ? 8u : dlc); /* DLC 9..15 means 8 bytes in classic CAN */
        const uint32_t w[2] = {m->RDLR, m->RDHR};
        for (uint32_t i = 0u; i < f.len; ++i) {
            f.data[i] = (uint8_t)(w[i / 4u] >> (8u * (i % 4u)));
        }
        *rfr = CAN_RFR_RFOM; /* release the output mailbox */
        /* FMP is only updated once the release is done (RFOM back to 0); reading it earlier
         * could see the old count and read the same frame twice. Bounded wait. */
        for (uint32_t i = 0u; i < 64u && (*rfr & CAN_RFR_RFOM) != 0u; ++i) {
        }
        pcw_stm32_can_on_rx(&f);
    }
}

void CAN1_RX0_IRQHandler(void)
{
    rx_fifo(&s_can[0], 0u);
}

void CAN1_RX1_IRQHandler(void)
{
    rx_fifo(&s_can[0], 1u);
}

void CAN2_RX0_IRQHandler(void)
{
    rx_fifo(&s_can[1], 0u);
}

void CAN2_RX1_IRQHandler(void)
{
    rx_fifo(&s_can[1], 1u);
}

static void sce_isr(pcw_can_drv_t *d)
{
    stm32_can_t *const can = d->regs;
    const uint32_t esr = can->ESR;
    switch ((esr & CAN_ESR_LEC_MASK) >> CAN_ESR_LEC_POS) {
    case 1u: ++d->st.stuff_errors; break;
    case 2u: ++d->st.form_errors; break;
    case 3u: ++d->st.ack_errors; break;
    case 4u: /* bit recessive error */
    case 5u: ++d->st.bit_errors; break; /* bit dominant error */
    case 6u: ++d->st.crc_errors; break;
    default: break; /* 0: none, 7: none since software set it */
    }
    can->ESR = 7u << CAN_ESR_LEC_POS;
    if ((esr & CAN_ESR_BOFF) != 0u && !d->bus_off) {
        d->bus_off = true;
        ++d->st.bus_off_count;
        can->TSR = CAN_TSR_ABRQ0 | CAN_TSR_ABRQ1 | CAN_TSR_ABRQ2;
        d->st.tx_overruns += d->txq_head - d->txq_tail;
        d->txq_tail = d->txq_head;
    }
    can->MSR = CAN_MSR_ERRI; /* rc_w1 */
}

void CAN1_SCE_IRQHandler(void)
{
    sce_isr(&s_can[0]);
}

void CAN2_SCE_IRQHandler(void)
{
    sce_isr(&s_can[1]);
}

/* A request still pending with the same frame as at the previous poll (one tick, 2 ms, about 15
 * frame times at 1 Mbit/s) makes no progress: nobody acknowledges (alone on the bus, error
 * passive) or higher-priority traffic starves it. Its data is stale by now, so every mailbox is
 * aborted and the queue dropped; the application's next cycle sends fresh frames. */
static void drop_stale_tx(pcw_can_drv_t *d)
{
    stm32_can_t *const can = d->regs;
    pcw_stm32_critical_enter();
    const uint32_t tsr = can->TSR;
    bool stuck = false;
    for (uint32_t mb = 0u; mb < 3u; ++mb) {
        const bool pending = (tsr & (CAN_TSR_TME0 << mb)) == 0u;
        if (pending && d->mb_seq[mb] == d->mb_seen[mb]) {
            stuck = true;
        }
        d->mb_seen[mb] = d->mb_seq[mb];
    }
    if (stuck) {
        uint32_t dropped = d->txq_head - d->txq_tail;
        for (uint32_t mb = 0u; mb < 3u; ++mb) {
            dropped += (tsr & (CAN_TSR_TME0 << mb)) == 0u ? 1u : 0u;
        }
        can->TSR = CAN_TSR_ABRQ0 | CAN_TSR_ABRQ1 | CAN_TSR_ABRQ2;
        d->txq_tail = d->txq_head;
        d->st.tx_overruns += dropped;
    }
    pcw_stm32_critical_exit();
}

static void poll_one(pcw_can_drv_t *d, uint64_t now_us)
{
    if (!d->started) {
        return;
    }
    stm32_can_t *const can = d->regs;
    if (!d->bus_off) {
        drop_stale_tx(d);
    }
    const uint32_t esr = can->ESR;
    if (d->bus_off && !d->recovering) {
        if (d->bus_off_at_us == 0u) {
            d->bus_off_at_us = now_us;
        }
        if (now_us - d->bus_off_at_us >= (uint64_t)d->backoff_ms * 1000u) {
            /* Init mode and back starts the 128 x 11 recessive-bit wait (§32.7.6). */
            can->MCR |= CAN_MCR_INRQ;
            if (wait_msr(d, CAN_MSR_INAK, CAN_MSR_INAK) == PCW_OK) {
                can->MCR &= ~CAN_MCR_INRQ;
                d->recovering = true;
            }
        }
        return;
    }
    if (d->recovering && (esr & CAN_ESR_BOFF) == 0u) {
        pcw_stm32_critical_enter();
        d->recovering = false;
        d->bus_off = false;
        d->bus_off_at_us = 0u;
        d->active_since_us = now_us;
        uint32_t next = d->backoff_ms * 2u;
        d->backoff_ms = next > PCW_CFG_CAN_BACKOFF_MAX_MS ? PCW_CFG_CAN_BACKOFF_MAX_MS : next;
        pcw_stm32_critical_exit();
        return;
    }
    if ((esr & (CAN_ESR_EWGF | CAN_ESR_EPVF | CAN_ESR_BOFF)) != 0u) {
        d->active_since_us = now_us;
    } else if (now_us - d->active_since_us >= (uint64_t)PCW_CFG_CAN_BACKOFF_RESET_MS * 1000u) {
        d->backoff_ms = PCW_CFG_CAN_BACKOFF_MIN_MS;
    }
}

void pcw_stm32_can_poll(uint64_t now_us)
{
    for (uint8_t b = 0u; b < PCW_STM32_CAN_CONTROLLERS; ++b) {
        poll_one(&s_can[b], now_us);
    }
}

pcw_status_t pcw_stm32_can_status(uint8_t bus, pcw_can_status_t *status)
{
    const pcw_can_drv_t *const d = drv(bus);
    if (status == NULL || d == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_stm32_critical_enter();
    *status = d->st;
    pcw_stm32_critical_exit();
    if (!d->started) {
        status->state = PCW_CAN_STATE_STOPPED;
        return PCW_OK;
    }
    const uint32_t esr = d->regs->ESR;
    status->tx_err_cnt = (uint8_t)(esr >> CAN_ESR_TEC_POS);
    status->rx_err_cnt = (uint8_t)(esr >> CAN_ESR_REC_POS);
    if ((esr & CAN_ESR_BOFF) != 0u || d->bus_off) {
        status->state = PCW_CAN_STATE_BUS_OFF;
        status->tx_err_cnt = 255u; /* TEC has wrapped past 255 in bus-off; report saturated */
    } else if ((esr & CAN_ESR_EPVF) != 0u) {
        status->state = PCW_CAN_STATE_ERROR_PASSIVE;
    } else if ((esr & CAN_ESR_EWGF) != 0u) {
        status->state = PCW_CAN_STATE_ERROR_WARNING;
    } else {
        status->state = PCW_CAN_STATE_ERROR_ACTIVE;
    }
    return PCW_OK;
}
