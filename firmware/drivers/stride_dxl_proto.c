/* stride_dxl_proto: Dynamixel Protocol 2.0 CRC, encoder, streaming decoder (see header). */
#include "stride_dxl_proto.h"

#include <string.h>

static const uint8_t HEADER[4] = {0xFF, 0xFF, 0xFD, 0x00};

/* CRC-16 (polynomial 0x8005, MSB first, no reflection), four bytes a step (slicing by
 * four): the bus driver runs it over every byte sent and received, some 560 a tick, and
 * bit by bit it was the largest cost of a tick's bus I/O on the board. crc_t[0] is the
 * one-byte table; crc_t[k] is the effect of a byte followed by k zero bytes,
 * crc_t[k][i] = (crc_t[k-1][i] << 8) ^ crc_t[0][crc_t[k-1][i] >> 8] (16 bits). Generated
 * from the polynomial; host/tests/test_dxl_c_codec.py checks every entry against the
 * bitwise definition. */
static const uint16_t crc_t[4][256] = {
    {
        0x0000u, 0x8005u, 0x800Fu, 0x000Au, 0x801Bu, 0x001Eu, 0x0014u, 0x8011u,
        0x8033u, 0x0036u, 0x003Cu, 0x8039u, 0x0028u, 0x802Du, 0x8027u, 0x0022u,
        0x8063u, 0x0066u, 0x006Cu, 0x8069u, 0x0078u, 0x807Du, 0x8077u, 0x0072u,
        0x0050u, 0x8055u, 0x805Fu, 0x005Au, 0x804Bu, 0x004Eu, 0x0044u, 0x8041u,
        0x80C3u, 0x00C6u, 0x00CCu, 0x80C9u, 0x00D8u, 0x80DDu, 0x80D7u, 0x00D2u,
        0x00F0u, 0x80F5u, 0x80FFu, 0x00FAu, 0x80EBu, 0x00EEu, 0x00E4u, 0x80E1u,
        0x00A0u, 0x80A5u, 0x80AFu, 0x00AAu, 0x80BBu, 0x00BEu, 0x00B4u, 0x80B1u,
        0x8093u, 0x0096u, 0x009Cu, 0x8099u, 0x0088u, 0x808Du, 0x8087u, 0x0082u,
        0x8183u, 0x0186u, 0x018Cu, 0x8189u, 0x0198u, 0x819Du, 0x8197u, 0x0192u,
        0x01B0u, 0x81B5u, 0x81BFu, 0x01BAu, 0x81ABu, 0x01AEu, 0x01A4u, 0x81A1u,
        0x01E0u, 0x81E5u, 0x81EFu, 0x01EAu, 0x81FBu, 0x01FEu, 0x01F4u, 0x81F1u,
        0x81D3u, 0x01D6u, 0x01DCu, 0x81D9u, 0x01C8u, 0x81CDu, 0x81C7u, 0x01C2u,
        0x0140u, 0x8145u, 0x814Fu, 0x014Au, 0x815Bu, 0x015Eu, 0x0154u, 0x8151u,
        0x8173u, 0x0176u, 0x017Cu, 0x8179u, 0x0168u, 0x816Du, 0x8167u, 0x0162u,
        0x8123u, 0x0126u, 0x012Cu, 0x8129u, 0x0138u, 0x813Du, 0x8137u, 0x0132u,
        0x0110u, 0x8115u, 0x811Fu, 0x011Au, 0x810Bu, 0x010Eu, 0x0104u, 0x8101u,
        0x8303u, 0x0306u, 0x030Cu, 0x8309u, 0x0318u, 0x831Du, 0x8317u, 0x0312u,
        0x0330u, 0x8335u, 0x833Fu, 0x033Au, 0x832Bu, 0x032Eu, 0x0324u, 0x8321u,
        0x0360u, 0x8365u, 0x836Fu, 0x036Au, 0x837Bu, 0x037Eu, 0x0374u, 0x8371u,
        0x8353u, 0x0356u, 0x035Cu, 0x8359u, 0x0348u, 0x834Du, 0x8347u, 0x0342u,
        0x03C0u, 0x83C5u, 0x83CFu, 0x03CAu, 0x83DBu, 0x03DEu, 0x03D4u, 0x83D1u,
        0x83F3u, 0x03F6u, 0x03FCu, 0x83F9u, 0x03E8u, 0x83EDu, 0x83E7u, 0x03E2u,
        0x83A3u, 0x03A6u, 0x03ACu, 0x83A9u, 0x03B8u, 0x83BDu, 0x83B7u, 0x03B2u,
        0x0390u, 0x8395u, 0x839Fu, 0x039Au, 0x838Bu, 0x038Eu, 0x0384u, 0x8381u,
        0x0280u, 0x8285u, 0x828Fu, 0x028Au, 0x829Bu, 0x029Eu, 0x0294u, 0x8291u,
        0x82B3u, 0x02B6u, 0x02BCu, 0x82B9u, 0x02A8u, 0x82ADu, 0x82A7u, 0x02A2u,
        0x82E3u, 0x02E6u, 0x02ECu, 0x82E9u, 0x02F8u, 0x82FDu, 0x82F7u, 0x02F2u,
        0x02D0u, 0x82D5u, 0x82DFu, 0x02DAu, 0x82CBu, 0x02CEu, 0x02C4u, 0x82C1u,
        0x8243u, 0x0246u, 0x024Cu, 0x8249u, 0x0258u, 0x825Du, 0x8257u, 0x0252u,
        0x0270u, 0x8275u, 0x827Fu, 0x027Au, 0x826Bu, 0x026Eu, 0x0264u, 0x8261u,
        0x0220u, 0x8225u, 0x822Fu, 0x022Au, 0x823Bu, 0x023Eu, 0x0234u, 0x8231u,
        0x8213u, 0x0216u, 0x021Cu, 0x8219u, 0x0208u, 0x820Du, 0x8207u, 0x0202u,
    },
    {
        0x0000u, 0x8603u, 0x8C03u, 0x0A00u, 0x9803u, 0x1E00u, 0x1400u, 0x9203u,
        0xB003u, 0x3600u, 0x3C00u, 0xBA03u, 0x2800u, 0xAE03u, 0xA403u, 0x2200u,
        0xE003u, 0x6600u, 0x6C00u, 0xEA03u, 0x7800u, 0xFE03u, 0xF403u, 0x7200u,
        0x5000u, 0xD603u, 0xDC03u, 0x5A00u, 0xC803u, 0x4E00u, 0x4400u, 0xC203u,
        0x4003u, 0xC600u, 0xCC00u, 0x4A03u, 0xD800u, 0x5E03u, 0x5403u, 0xD200u,
        0xF000u, 0x7603u, 0x7C03u, 0xFA00u, 0x6803u, 0xEE00u, 0xE400u, 0x6203u,
        0xA000u, 0x2603u, 0x2C03u, 0xAA00u, 0x3803u, 0xBE00u, 0xB400u, 0x3203u,
        0x1003u, 0x9600u, 0x9C00u, 0x1A03u, 0x8800u, 0x0E03u, 0x0403u, 0x8200u,
        0x8006u, 0x0605u, 0x0C05u, 0x8A06u, 0x1805u, 0x9E06u, 0x9406u, 0x1205u,
        0x3005u, 0xB606u, 0xBC06u, 0x3A05u, 0xA806u, 0x2E05u, 0x2405u, 0xA206u,
        0x6005u, 0xE606u, 0xEC06u, 0x6A05u, 0xF806u, 0x7E05u, 0x7405u, 0xF206u,
        0xD006u, 0x5605u, 0x5C05u, 0xDA06u, 0x4805u, 0xCE06u, 0xC406u, 0x4205u,
        0xC005u, 0x4606u, 0x4C06u, 0xCA05u, 0x5806u, 0xDE05u, 0xD405u, 0x5206u,
        0x7006u, 0xF605u, 0xFC05u, 0x7A06u, 0xE805u, 0x6E06u, 0x6406u, 0xE205u,
        0x2006u, 0xA605u, 0xAC05u, 0x2A06u, 0xB805u, 0x3E06u, 0x3406u, 0xB205u,
        0x9005u, 0x1606u, 0x1C06u, 0x9A05u, 0x0806u, 0x8E05u, 0x8405u, 0x0206u,
        0x8009u, 0x060Au, 0x0C0Au, 0x8A09u, 0x180Au, 0x9E09u, 0x9409u, 0x120Au,
        0x300Au, 0xB609u, 0xBC09u, 0x3A0Au, 0xA809u, 0x2E0Au, 0x240Au, 0xA209u,
        0x600Au, 0xE609u, 0xEC09u, 0x6A0Au, 0xF809u, 0x7E0Au, 0x740Au, 0xF209u,
        0xD009u, 0x560Au, 0x5C0Au, 0xDA09u, 0x480Au, 0xCE09u, 0xC409u, 0x420Au,
        0xC00Au, 0x4609u, 0x4C09u, 0xCA0Au, 0x5809u, 0xDE0Au, 0xD40Au, 0x5209u,
        0x7009u, 0xF60Au, 0xFC0Au, 0x7A09u, 0xE80Au, 0x6E09u, 0x6409u, 0xE20Au,
        0x2009u, 0xA60Au, 0xAC0Au, 0x2A09u, 0xB80Au, 0x3E09u, 0x3409u, 0xB20Au,
        0x900Au, 0x1609u, 0x1C09u, 0x9A0Au, 0x0809u, 0x8E0Au, 0x840Au, 0x0209u,
        0x000Fu, 0x860Cu, 0x8C0Cu, 0x0A0Fu, 0x980Cu, 0x1E0Fu, 0x140Fu, 0x920Cu,
        0xB00Cu, 0x360Fu, 0x3C0Fu, 0xBA0Cu, 0x280Fu, 0xAE0Cu, 0xA40Cu, 0x220Fu,
        0xE00Cu, 0x660Fu, 0x6C0Fu, 0xEA0Cu, 0x780Fu, 0xFE0Cu, 0xF40Cu, 0x720Fu,
        0x500Fu, 0xD60Cu, 0xDC0Cu, 0x5A0Fu, 0xC80Cu, 0x4E0Fu, 0x440Fu, 0xC20Cu,
        0x400Cu, 0xC60Fu, 0xCC0Fu, 0x4A0Cu, 0xD80Fu, 0x5E0Cu, 0x540Cu, 0xD20Fu,
        0xF00Fu, 0x760Cu, 0x7C0Cu, 0xFA0Fu, 0x680Cu, 0xEE0Fu, 0xE40Fu, 0x620Cu,
        0xA00Fu, 0x260Cu, 0x2C0Cu, 0xAA0Fu, 0x380Cu, 0xBE0Fu, 0xB40Fu, 0x320Cu,
        0x100Cu, 0x960Fu, 0x9C0Fu, 0x1A0Cu, 0x880Fu, 0x0E0Cu, 0x040Cu, 0x820Fu,
    },
    {
        0x0000u, 0x8017u, 0x802Bu, 0x003Cu, 0x8053u, 0x0044u, 0x0078u, 0x806Fu,
        0x80A3u, 0x00B4u, 0x0088u, 0x809Fu, 0x00F0u, 0x80E7u, 0x80DBu, 0x00CCu,
        0x8143u, 0x0154u, 0x0168u, 0x817Fu, 0x0110u, 0x8107u, 0x813Bu, 0x012Cu,
        0x01E0u, 0x81F7u, 0x81CBu, 0x01DCu, 0x81B3u, 0x01A4u, 0x0198u, 0x818Fu,
        0x8283u, 0x0294u, 0x02A8u, 0x82BFu, 0x02D0u, 0x82C7u, 0x82FBu, 0x02ECu,
        0x0220u, 0x8237u, 0x820Bu, 0x021Cu, 0x8273u, 0x0264u, 0x0258u, 0x824Fu,
        0x03C0u, 0x83D7u, 0x83EBu, 0x03FCu, 0x8393u, 0x0384u, 0x03B8u, 0x83AFu,
        0x8363u, 0x0374u, 0x0348u, 0x835Fu, 0x0330u, 0x8327u, 0x831Bu, 0x030Cu,
        0x8503u, 0x0514u, 0x0528u, 0x853Fu, 0x0550u, 0x8547u, 0x857Bu, 0x056Cu,
        0x05A0u, 0x85B7u, 0x858Bu, 0x059Cu, 0x85F3u, 0x05E4u, 0x05D8u, 0x85CFu,
        0x0440u, 0x8457u, 0x846Bu, 0x047Cu, 0x8413u, 0x0404u, 0x0438u, 0x842Fu,
        0x84E3u, 0x04F4u, 0x04C8u, 0x84DFu, 0x04B0u, 0x84A7u, 0x849Bu, 0x048Cu,
        0x0780u, 0x8797u, 0x87ABu, 0x07BCu, 0x87D3u, 0x07C4u, 0x07F8u, 0x87EFu,
        0x8723u, 0x0734u, 0x0708u, 0x871Fu, 0x0770u, 0x8767u, 0x875Bu, 0x074Cu,
        0x86C3u, 0x06D4u, 0x06E8u, 0x86FFu, 0x0690u, 0x8687u, 0x86BBu, 0x06ACu,
        0x0660u, 0x8677u, 0x864Bu, 0x065Cu, 0x8633u, 0x0624u, 0x0618u, 0x860Fu,
        0x8A03u, 0x0A14u, 0x0A28u, 0x8A3Fu, 0x0A50u, 0x8A47u, 0x8A7Bu, 0x0A6Cu,
        0x0AA0u, 0x8AB7u, 0x8A8Bu, 0x0A9Cu, 0x8AF3u, 0x0AE4u, 0x0AD8u, 0x8ACFu,
        0x0B40u, 0x8B57u, 0x8B6Bu, 0x0B7Cu, 0x8B13u, 0x0B04u, 0x0B38u, 0x8B2Fu,
        0x8BE3u, 0x0BF4u, 0x0BC8u, 0x8BDFu, 0x0BB0u, 0x8BA7u, 0x8B9Bu, 0x0B8Cu,
        0x0880u, 0x8897u, 0x88ABu, 0x08BCu, 0x88D3u, 0x08C4u, 0x08F8u, 0x88EFu,
        0x8823u, 0x0834u, 0x0808u, 0x881Fu, 0x0870u, 0x8867u, 0x885Bu, 0x084Cu,
        0x89C3u, 0x09D4u, 0x09E8u, 0x89FFu, 0x0990u, 0x8987u, 0x89BBu, 0x09ACu,
        0x0960u, 0x8977u, 0x894Bu, 0x095Cu, 0x8933u, 0x0924u, 0x0918u, 0x890Fu,
        0x0F00u, 0x8F17u, 0x8F2Bu, 0x0F3Cu, 0x8F53u, 0x0F44u, 0x0F78u, 0x8F6Fu,
        0x8FA3u, 0x0FB4u, 0x0F88u, 0x8F9Fu, 0x0FF0u, 0x8FE7u, 0x8FDBu, 0x0FCCu,
        0x8E43u, 0x0E54u, 0x0E68u, 0x8E7Fu, 0x0E10u, 0x8E07u, 0x8E3Bu, 0x0E2Cu,
        0x0EE0u, 0x8EF7u, 0x8ECBu, 0x0EDCu, 0x8EB3u, 0x0EA4u, 0x0E98u, 0x8E8Fu,
        0x8D83u, 0x0D94u, 0x0DA8u, 0x8DBFu, 0x0DD0u, 0x8DC7u, 0x8DFBu, 0x0DECu,
        0x0D20u, 0x8D37u, 0x8D0Bu, 0x0D1Cu, 0x8D73u, 0x0D64u, 0x0D58u, 0x8D4Fu,
        0x0CC0u, 0x8CD7u, 0x8CEBu, 0x0CFCu, 0x8C93u, 0x0C84u, 0x0CB8u, 0x8CAFu,
        0x8C63u, 0x0C74u, 0x0C48u, 0x8C5Fu, 0x0C30u, 0x8C27u, 0x8C1Bu, 0x0C0Cu,
    },
    {
        0x0000u, 0x9403u, 0xA803u, 0x3C00u, 0xD003u, 0x4400u, 0x7800u, 0xEC03u,
        0x2003u, 0xB400u, 0x8800u, 0x1C03u, 0xF000u, 0x6403u, 0x5803u, 0xCC00u,
        0x4006u, 0xD405u, 0xE805u, 0x7C06u, 0x9005u, 0x0406u, 0x3806u, 0xAC05u,
        0x6005u, 0xF406u, 0xC806u, 0x5C05u, 0xB006u, 0x2405u, 0x1805u, 0x8C06u,
        0x800Cu, 0x140Fu, 0x280Fu, 0xBC0Cu, 0x500Fu, 0xC40Cu, 0xF80Cu, 0x6C0Fu,
        0xA00Fu, 0x340Cu, 0x080Cu, 0x9C0Fu, 0x700Cu, 0xE40Fu, 0xD80Fu, 0x4C0Cu,
        0xC00Au, 0x5409u, 0x6809u, 0xFC0Au, 0x1009u, 0x840Au, 0xB80Au, 0x2C09u,
        0xE009u, 0x740Au, 0x480Au, 0xDC09u, 0x300Au, 0xA409u, 0x9809u, 0x0C0Au,
        0x801Du, 0x141Eu, 0x281Eu, 0xBC1Du, 0x501Eu, 0xC41Du, 0xF81Du, 0x6C1Eu,
        0xA01Eu, 0x341Du, 0x081Du, 0x9C1Eu, 0x701Du, 0xE41Eu, 0xD81Eu, 0x4C1Du,
        0xC01Bu, 0x5418u, 0x6818u, 0xFC1Bu, 0x1018u, 0x841Bu, 0xB81Bu, 0x2C18u,
        0xE018u, 0x741Bu, 0x481Bu, 0xDC18u, 0x301Bu, 0xA418u, 0x9818u, 0x0C1Bu,
        0x0011u, 0x9412u, 0xA812u, 0x3C11u, 0xD012u, 0x4411u, 0x7811u, 0xEC12u,
        0x2012u, 0xB411u, 0x8811u, 0x1C12u, 0xF011u, 0x6412u, 0x5812u, 0xCC11u,
        0x4017u, 0xD414u, 0xE814u, 0x7C17u, 0x9014u, 0x0417u, 0x3817u, 0xAC14u,
        0x6014u, 0xF417u, 0xC817u, 0x5C14u, 0xB017u, 0x2414u, 0x1814u, 0x8C17u,
        0x803Fu, 0x143Cu, 0x283Cu, 0xBC3Fu, 0x503Cu, 0xC43Fu, 0xF83Fu, 0x6C3Cu,
        0xA03Cu, 0x343Fu, 0x083Fu, 0x9C3Cu, 0x703Fu, 0xE43Cu, 0xD83Cu, 0x4C3Fu,
        0xC039u, 0x543Au, 0x683Au, 0xFC39u, 0x103Au, 0x8439u, 0xB839u, 0x2C3Au,
        0xE03Au, 0x7439u, 0x4839u, 0xDC3Au, 0x3039u, 0xA43Au, 0x983Au, 0x0C39u,
        0x0033u, 0x9430u, 0xA830u, 0x3C33u, 0xD030u, 0x4433u, 0x7833u, 0xEC30u,
        0x2030u, 0xB433u, 0x8833u, 0x1C30u, 0xF033u, 0x6430u, 0x5830u, 0xCC33u,
        0x4035u, 0xD436u, 0xE836u, 0x7C35u, 0x9036u, 0x0435u, 0x3835u, 0xAC36u,
        0x6036u, 0xF435u, 0xC835u, 0x5C36u, 0xB035u, 0x2436u, 0x1836u, 0x8C35u,
        0x0022u, 0x9421u, 0xA821u, 0x3C22u, 0xD021u, 0x4422u, 0x7822u, 0xEC21u,
        0x2021u, 0xB422u, 0x8822u, 0x1C21u, 0xF022u, 0x6421u, 0x5821u, 0xCC22u,
        0x4024u, 0xD427u, 0xE827u, 0x7C24u, 0x9027u, 0x0424u, 0x3824u, 0xAC27u,
        0x6027u, 0xF424u, 0xC824u, 0x5C27u, 0xB024u, 0x2427u, 0x1827u, 0x8C24u,
        0x802Eu, 0x142Du, 0x282Du, 0xBC2Eu, 0x502Du, 0xC42Eu, 0xF82Eu, 0x6C2Du,
        0xA02Du, 0x342Eu, 0x082Eu, 0x9C2Du, 0x702Eu, 0xE42Du, 0xD82Du, 0x4C2Eu,
        0xC028u, 0x542Bu, 0x682Bu, 0xFC28u, 0x102Bu, 0x8428u, 0xB828u, 0x2C2Bu,
        0xE02Bu, 0x7428u, 0x4828u, 0xDC2Bu, 0x3028u, 0xA42Bu, 0x982Bu, 0x0C28u,
    },
};

/* One step of the CRC: a word (four bytes, first byte lowest) through the four tables, or
 * one byte through the first. Bits above 16 of c collect garbage that never reaches bits
 * 8..15, the only ones read, so neither step masks it. */
static inline __attribute__((always_inline)) uint32_t crc_word(uint32_t c, const uint8_t *p, const uint16_t *t0,
                                                              const uint16_t *t1, const uint16_t *t2,
                                                              const uint16_t *t3)
{
    const uint32_t w = stride_dxl_get32(p);
    return (uint32_t)t3[((c >> 8) ^ w) & 0xFFu] ^ t2[(c ^ (w >> 8)) & 0xFFu] ^ t1[(w >> 16) & 0xFFu] ^ t0[w >> 24];
}

static inline __attribute__((always_inline)) uint32_t crc_byte(uint32_t c, uint8_t byte, const uint16_t *t0)
{
    return (c << 8) ^ t0[((c >> 8) ^ byte) & 0xFFu];
}

/* The CRC over n bytes: words, then the last bytes one at a time (inline, so a fast
 * reply's first segment costs no call). */
static inline __attribute__((always_inline)) uint32_t crc_run(uint32_t c, const uint8_t *data, size_t n)
{
    const uint16_t *t0 = crc_t[0], *t1 = crc_t[1], *t2 = crc_t[2], *t3 = crc_t[3];
    for (const uint8_t *end4 = data + (n & ~(size_t)3u); data < end4; data += 4) c = crc_word(c, data, t0, t1, t2, t3);
    for (const uint8_t *end = data + (n & 3u); data < end; data++) c = crc_byte(c, *data, t0);
    return c;
}

uint16_t stride_dxl_crc16(uint16_t crc, const uint8_t *data, size_t n) { return (uint16_t)crc_run(crc, data, n); }

/* Whether the 0xFD at data[i] ends FF FF FD (the bytes before data[0]: the instruction) */
static bool stuffed_at(uint8_t inst, const uint8_t *data, size_t i)
{
    if (i == 0) return false; /* only the instruction byte before it */
    return data[i - 1] == 0xFF && (i >= 2 ? data[i - 2] : inst) == 0xFF;
}

/* Whether the instruction byte and data[0..n) hold FF FF FD, the pattern stuffing breaks up
 * (the stuffed area is the instruction and its parameters). Only a 0xFD can end one, so a
 * word at a time first (the per-tick SYNC_WRITE has some 130 parameter bytes): a byte of
 * w ^ 0xFDFDFDFD is zero exactly where w has 0xFD, and (x - 0x01..) & ~x & 0x80.. is
 * non-zero exactly when a byte of x is zero; then a word with a 0xFD a byte at a time. A
 * lone 0xFD is common (a goal's low byte, the cycle's tag: about one tick in eight), the
 * pattern is not, so the usual packet is one copy. */
static bool needs_stuffing(uint8_t inst, const uint8_t *data, size_t n)
{
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        uint32_t w;
        memcpy(&w, &data[i], 4);
        w ^= 0xFDFDFDFDu;
        if ((w - 0x01010101u) & ~w & 0x80808080u)
            for (size_t j = i; j < i + 4; j++)
                if (data[j] == 0xFD && stuffed_at(inst, data, j))
                    return true;
    }
    for (; i < n; i++)
        if (data[i] == 0xFD && stuffed_at(inst, data, i))
            return true;
    return false;
}

size_t stride_dxl_encode(uint8_t *out, size_t cap, uint8_t id, uint8_t inst, const uint8_t *params, size_t n)
{
    if (id > STRIDE_DXL_BROADCAST_ID || cap < stride_dxl_packet_len(n))
        return 0;
    memcpy(out, HEADER, 4);
    out[4] = id;
    size_t k = STRIDE_DXL_HEADER_LEN;
    out[k++] = inst;
    if (!needs_stuffing(inst, params, n)) { /* nothing to stuff (the usual case): one copy */
        if (n)
            memcpy(&out[k], params, n);
        k += n;
    } else {
        for (size_t i = 0; i < n; i++) {
            if (k + 3 > cap) /* room for this byte, a stuffing byte and the CRC */
                return 0;
            out[k++] = params[i];
            if (params[i] == 0xFD && k >= STRIDE_DXL_HEADER_LEN + 3 && out[k - 2] == 0xFF && out[k - 3] == 0xFF) {
                if (k + 3 > cap)
                    return 0;
                out[k++] = 0xFD;
            }
        }
    }
    if (k + 2 > cap || k - STRIDE_DXL_HEADER_LEN + 2 > 0xFFFFu)
        return 0;
    stride_dxl_put16(&out[5], (uint16_t)(k - STRIDE_DXL_HEADER_LEN + 2));
    stride_dxl_put16(&out[k], stride_dxl_crc16(0, out, k));
    return k + 2;
}

void stride_dxl_decoder_init(stride_dxl_decoder *d)
{
    memset(d, 0, sizeof *d);
}

static void forget_scan(stride_dxl_decoder *d)
{
    d->scan = 0;
    d->need = 0;
    d->n_cand = d->cand_overflow = 0;
}

void stride_dxl_decoder_reset(stride_dxl_decoder *d)
{
    d->len = 0;
    forget_scan(d);
}

size_t stride_dxl_decoder_push(stride_dxl_decoder *d, const uint8_t *data, size_t n)
{
    size_t room = STRIDE_DXL_RX_BUF - d->len;
    if (n > room)
        n = room;
    memcpy(&d->buf[d->len], data, n);
    d->len = (uint16_t)(d->len + n);
    return n;
}

void stride_dxl_decoder_commit(stride_dxl_decoder *d, size_t n)
{
    size_t room = STRIDE_DXL_RX_BUF - d->len;
    d->len = (uint16_t)(d->len + (n < room ? n : room));
}

static void drop(stride_dxl_decoder *d, size_t n)
{
    if (n > d->len)
        n = d->len;
    memmove(d->buf, &d->buf[n], d->len - n);
    d->len = (uint16_t)(d->len - n);
    d->discarded += (uint32_t)n;
    forget_scan(d);
}

static bool header_at(const uint8_t *b) { return b[0] == 0xFF && b[1] == 0xFF && b[2] == 0xFD && b[3] == 0x00; }

/* Offset of the first full header at or after start, or d->len when none. (Byte compares,
 * not memcmp: this runs over every byte of a reply, a few bytes a call.) */
static size_t find_header(const stride_dxl_decoder *d, size_t start)
{
    for (size_t i = start; i + 4 <= d->len; i++)
        if (d->buf[i] == 0xFF && header_at(&d->buf[i]))
            return i;
    return d->len;
}

static uint16_t frame_len(const uint8_t *b) { return stride_dxl_get16(&b[5]); }

static bool len_ok(uint16_t len) { return len >= 3u && len <= STRIDE_DXL_RX_BUF - STRIDE_DXL_HEADER_LEN; }

static bool crc_ok(const uint8_t *b, size_t total)
{
    return stride_dxl_crc16(0, b, total - 2) == stride_dxl_get16(&b[total - 2]);
}

void stride_dxl_decoder_expect_fast(stride_dxl_decoder *d, const uint16_t *lengths, size_t n)
{
    d->fast_total = 0;
    d->fast_n = 0;
    d->fast_have = 0;
    d->fast_seg = 0;
    if (n == 0 || n > STRIDE_DXL_MAX_PARTS)
        return;
    /* header, INST, then ERR ID data CRC per servo: servo k's CRC follows its data; from one
     * check point to the next, CRC, ERR, ID and the next servo's data */
    size_t same = 1;
    while (same < n && lengths[same] == lengths[0]) same++;
    const size_t seg = 4u + lengths[0];
    size_t total;
    if (same == n && seg <= 255u) {
        /* one length for all (a fast sync read's): crc_ok_fast needs only the first check
         * point, and the spacing */
        total = 8u + n * seg;
        d->fast_at[0] = (uint16_t)(10u + lengths[0]);
        d->fast_seg = (uint8_t)seg;
    } else {
        size_t at = 9; /* the first servo's ID */
        for (size_t k = 0; k < n; k++) {
            at += 1u + lengths[k];
            if (k + 1 < n)
                d->fast_at[k] = (uint16_t)at;
            at += 2u + 1u; /* CRC, the next ERR */
        }
        total = at - 1u; /* no ERR after the last CRC */
    }
    if (total > STRIDE_DXL_RX_BUF) {
        d->fast_seg = 0;
        return;
    }
    d->fast_total = (uint16_t)total;
    d->fast_n = (uint8_t)(n - 1u);
}

/* The CRC on over nw words and nt bytes from *pp, which moves past them: plain loops */
static inline __attribute__((always_inline)) uint32_t crc_span(uint32_t c, const uint8_t **pp, size_t nw, size_t nt,
                                                              const uint16_t *t0, const uint16_t *t1,
                                                              const uint16_t *t2, const uint16_t *t3)
{
    const uint8_t *p = *pp;
#pragma GCC unroll 1
    for (size_t i = 0; i < nw; i++, p += 4) c = crc_word(c, p, t0, t1, t2, t3);
#pragma GCC unroll 1
    for (size_t i = 0; i < nt; i++, p++) c = crc_byte(c, *p, t0);
    *pp = p;
    return c;
}

/* The check points 1 .. n-1 of segments of NW words and NT bytes each, from *pp: with NW
 * and NT constants (the usual layouts below) the compiler lays each segment out for its
 * counts, with nothing worked out per segment at run time. */
static inline __attribute__((always_inline)) uint32_t crc_segments(stride_dxl_decoder *d, uint32_t c,
                                                                   const uint8_t **pp, int n, const size_t NW,
                                                                   const size_t NT)
{
    const uint16_t *t0 = crc_t[0], *t1 = crc_t[1], *t2 = crc_t[2], *t3 = crc_t[3];
    for (int k = 1; k < n; k++) {
        c = crc_span(c, pp, NW, NT, t0, t1, t2, t3);
        d->fast_crc[k] = (uint16_t)c;
    }
    return c;
}

/* crc_ok for the expected fast reply: the same check in segments, keeping the running CRC
 * at each servo's check point. The segments are short (a servo's CRC, ERR, ID and data:
 * some 9 bytes), so a segment's set-up matters as much as its words: when they are all one
 * length (fast_seg), the driver's usual lengths run with their counts constants, any other
 * one with its words and tail bytes counted once for all of them, in plain loops
 * (unrolled, their set-up cost more than a segment's two words). */
static __attribute__((noinline)) bool crc_ok_fast(stride_dxl_decoder *d, const uint8_t *b, size_t total)
{
    const uint16_t *t0 = crc_t[0], *t1 = crc_t[1], *t2 = crc_t[2], *t3 = crc_t[3];
    uint32_t c = 0;
    const uint8_t *p = b;
    const int n = d->fast_n;
    int k = 0;
    if (d->fast_seg && n > 1) {
        c = crc_run(c, b, d->fast_at[0]);
        d->fast_crc[0] = (uint16_t)c;
        p = b + d->fast_at[0];
        /* a segment is a servo's CRC, ERR, ID and data: 4 + 4 or 4 + 10 bytes for the
         * driver's position-only or full feedback, one more with its sequence tag */
        switch (d->fast_seg) {
        case 8u: c = crc_segments(d, c, &p, n, 2, 0); break;
        case 9u: c = crc_segments(d, c, &p, n, 2, 1); break;
        case 14u: c = crc_segments(d, c, &p, n, 3, 2); break;
        case 15u: c = crc_segments(d, c, &p, n, 3, 3); break;
        default: c = crc_segments(d, c, &p, n, d->fast_seg >> 2, d->fast_seg & 3u);
        }
        k = n;
    }
    for (; k <= n; k++) {
        const size_t len = (size_t)((k < n ? b + d->fast_at[k] : b + total - 2) - p);
        c = crc_span(c, &p, len >> 2, len & 3u, t0, t1, t2, t3);
        if (k < n) d->fast_crc[k] = (uint16_t)c;
    }
    return (uint16_t)c == stride_dxl_get16(&b[total - 2]);
}

/* A complete CRC-valid packet starts at off. */
static bool complete_at(const stride_dxl_decoder *d, size_t off)
{
    if (off + STRIDE_DXL_HEADER_LEN > d->len)
        return false;
    uint16_t len = frame_len(&d->buf[off]);
    size_t total = STRIDE_DXL_HEADER_LEN + len;
    return len_ok(len) && off + total <= d->len && crc_ok(&d->buf[off], total);
}

bool stride_dxl_decoder_next(stride_dxl_decoder *d, stride_dxl_packet *out)
{
    d->fast_have = 0;
    /* The common call while a long reply trickles in: its header is known, it is not complete
     * yet, no later header was seen inside it and none is among the new bytes. Nothing would
     * change but the searched mark, so only that moves (the full path below gives the same
     * result, at several times the cost). */
    if (d->need && d->len < d->need && d->n_cand == 0 && !d->cand_overflow && d->len < STRIDE_DXL_RX_BUF) {
        size_t c = find_header(d, d->scan > 1 ? d->scan : 1);
        if (c == d->len) {
            d->scan = (uint16_t)(d->len - 3); /* need > 0 means len >= the header's 7 bytes */
            return false;
        }
    }
    for (;;) {
        size_t h = find_header(d, 0);
        if (h == d->len) {
            /* keep a possible header prefix at the end */
            size_t keep = 0;
            for (size_t k = 3; k > 0; k--)
                if (d->len >= k && memcmp(&d->buf[d->len - k], HEADER, k) == 0) {
                    keep = k;
                    break;
                }
            drop(d, d->len - keep);
            return false;
        }
        if (h)
            drop(d, h);
        if (d->len < STRIDE_DXL_HEADER_LEN)
            return false;
        uint16_t len = frame_len(d->buf);
        if (!len_ok(len)) {
            drop(d, 1);
            continue;
        }
        size_t total = STRIDE_DXL_HEADER_LEN + len;
        if (d->len < total) {
            /* unfinished: give it up only when a complete packet after it proves it truncated,
             * or when it can never finish because the buffer is full */
            size_t nx = d->len;
            bool later = false;
            if (d->cand_overflow) {
                /* too many to remember: search it all again */
                for (nx = find_header(d, 1); nx < d->len; nx = find_header(d, nx + 1))
                    if (complete_at(d, nx)) {
                        later = true;
                        break;
                    }
            } else {
                /* the ones seen before, in order (they may have completed since), then the
                 * new bytes: the first complete one by position, as a full search finds */
                for (int k = 0; k < d->n_cand && !later; k++)
                    if (complete_at(d, d->cand[k])) {
                        later = true;
                        nx = d->cand[k];
                    }
                for (size_t c = find_header(d, d->scan > 1 ? d->scan : 1); !later && c < d->len;
                     c = find_header(d, c + 1)) {
                    if (complete_at(d, c)) {
                        later = true;
                        nx = c;
                    } else if (d->n_cand < STRIDE_DXL_MAX_CAND) {
                        d->cand[d->n_cand++] = (uint16_t)c;
                    } else {
                        d->cand_overflow = 1;
                    }
                }
                if (!later) d->scan = (uint16_t)(d->len >= 4 ? d->len - 3 : 1);
            }
            if (!later) d->need = (uint16_t)total;
            if (later) {
                drop(d, nx);
                continue;
            }
            if (d->len == STRIDE_DXL_RX_BUF) {
                drop(d, 1);
                continue;
            }
            return false;
        }
        const bool layout = total == d->fast_total && d->buf[4] == STRIDE_DXL_BROADCAST_ID &&
                            d->buf[7] == STRIDE_DXL_STATUS;
        if (!(layout ? crc_ok_fast(d, d->buf, total) : crc_ok(d->buf, total))) {
            d->crc_errors++;
            drop(d, 1);
            continue;
        }
        d->fast_have = layout;
        /* valid frame: body = buf[7 .. total-2) = INST [ERR] params (stuffed) */
        const uint8_t *b = d->buf;
        uint8_t id = b[4], inst = b[7];
        bool fast = inst == STRIDE_DXL_STATUS && id == STRIDE_DXL_BROADCAST_ID;
        size_t start = (inst == STRIDE_DXL_STATUS) ? 9 : 8;
        if (inst == STRIDE_DXL_STATUS && total < 11) { /* status without its ERR byte */
            drop(d, total);
            continue;
        }
        out->id = id;
        out->inst = inst;
        out->error = (inst == STRIDE_DXL_STATUS) ? b[8] : 0;
        /* copy INST [ERR] params, removing stuffing (FF FF FD FD -> FF FF FD) unless fast */
        size_t pre = start - STRIDE_DXL_HEADER_LEN, m = 0, end = total - 2;
        if (fast) { /* no stuffing to remove: one copy (a fast-read reply is the long one) */
            memcpy(out->params, &b[start], end - start);
            m = end - STRIDE_DXL_HEADER_LEN;
        } else {
            uint8_t p1 = 0, p2 = 0; /* the two output bytes before the current one */
            for (size_t i = STRIDE_DXL_HEADER_LEN; i < end; i++) {
                uint8_t c = b[i];
                if (m >= pre)
                    out->params[m - pre] = c;
                m++;
                if (c == 0xFD && p1 == 0xFF && p2 == 0xFF && i + 1 < end && b[i + 1] == 0xFD)
                    i++; /* the stuffing byte */
                p2 = p1;
                p1 = c;
            }
        }
        out->n_params = (uint16_t)(m - pre);
        drop(d, total);
        d->discarded -= (uint32_t)total; /* consumed, not discarded */
        d->packets++;
        return true;
    }
}

size_t stride_dxl_fast_split(const stride_dxl_packet *p, const uint16_t *lengths, size_t n, stride_dxl_fast_part *out)
{
    return stride_dxl_fast_split_checked(p, lengths, n, out, NULL);
}

size_t stride_dxl_fast_split_checked(const stride_dxl_packet *p, const uint16_t *lengths, size_t n,
                                     stride_dxl_fast_part *out, const uint16_t *running)
{
    if (p->inst != STRIDE_DXL_STATUS || p->id != STRIDE_DXL_BROADCAST_ID || n == 0)
        return 0;
    /* rebuild the running CRC: header, LEN, INST, then ERR ID data CRC per servo */
    size_t total_len = 1; /* INST */
    for (size_t k = 0; k < n; k++)
        total_len += (size_t)lengths[k] + 4u;
    if (total_len != (size_t)p->n_params + 1u + 1u + 2u) /* INST + ERR + params + final CRC */
        return 0;
    uint16_t crc = 0;
    if (!running) {
        uint8_t head[8] = {0xFF, 0xFF, 0xFD, 0x00, STRIDE_DXL_BROADCAST_ID, 0, 0, STRIDE_DXL_STATUS};
        stride_dxl_put16(&head[5], (uint16_t)total_len);
        crc = stride_dxl_crc16(0, head, sizeof head);
        /* the packet's params start after the first ERR byte; treat ERR as params[-1]. From
         * there the running CRC covers the params as they lie (a part's CRC, then the next
         * part's ERR, ID and data), so each part takes one CRC call up to its check point */
        crc = stride_dxl_crc16(crc, &p->error, 1);
    }
    size_t i = 0;    /* index into params of the current part's ID byte */
    size_t done = 0; /* params covered by crc */
    for (size_t k = 0; k < n; k++) {
        bool last = k + 1 == n;
        size_t need = 1u + lengths[k] + (last ? 0u : 2u + 1u); /* ID data [CRC ERR_next] */
        if (i + need > p->n_params)
            return k;
        size_t c = i + 1u + lengths[k]; /* this part's CRC */
        if (!running && !last) {
            crc = stride_dxl_crc16(crc, &p->params[done], c - done);
            done = c;
        } else if (!last) {
            crc = running[k];
        }
        out[k].id = p->params[i];
        out[k].error = i ? p->params[i - 1] : p->error;
        out[k].data = &p->params[i + 1];
        if (!last) {
            if (stride_dxl_get16(&p->params[c]) != crc)
                return k;
            i = c + 3;
        }
    }
    return n; /* the last CRC is the packet CRC, checked by the decoder */
}
